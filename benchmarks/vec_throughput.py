"""Agent-steps/s of the batched SB3 vector env with random actions (``[train]`` extra).

64 and 256 environments of ``paper_rect`` (10 robots each, one slot per robot), with the
default slot swaps and with ``slot_swaps=False``; batch resets included. Medians over repeats;
writes ``benchmarks/results/vec_throughput.json`` and prints a table.

    python benchmarks/vec_throughput.py [--quick]
"""

from __future__ import annotations

import argparse
import json
import statistics
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np

from cellular_ants_env.core import jit
from cellular_ants_env.files import write_text
from cellular_ants_env.speed import describe_machine, machine

RESULTS = Path(__file__).resolve().parent / "results" / "vec_throughput.json"


def agent_steps_per_s(n_envs: int, swaps: bool, steps: int, seed: int, kernels: str = "auto") -> float:
    from cellular_ants_env.training.vec_env import CellularAntsVecEnv  # the [train] extra; the table needs none

    env = CellularAntsVecEnv("paper_rect", n_envs=n_envs, seed=seed, slot_swaps=swaps, kernels=kernels)
    env.reset()
    pool = np.random.default_rng(seed).integers(0, 9, size=(16, env.num_envs))
    for k in range(5):
        env.step(pool[k])
    start = time.perf_counter()
    for k in range(steps):
        env.step(pool[k % 16])
    return steps * env.num_envs / (time.perf_counter() - start)


def table(result: dict[str, Any]) -> str:
    """The table of a ``vec_throughput.json`` (the docs make theirs from the JSON with this)."""
    line = describe_machine(result.get("machine", {}))
    lines = [line, ""] if line else []
    lines += ["| environments | slots | slot swaps | kernels | agent-steps/s |", "|---:|---:|---|---|---:|"]
    for r in result["results"]:
        shown = "on" if r["slot_swaps"] else "off"
        lines.append(f"| {r['n_envs']} | {r['slots']:,} | {shown} | {r['kernels']} | {r['agent_steps_per_s']:,.0f} |")
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--quick", action="store_true", help="fewer steps and repeats")
    parser.add_argument("--out", type=Path, default=RESULTS)
    args = parser.parse_args(argv)
    repeats, steps = (3, 100) if args.quick else (7, 300)
    rows: list[dict[str, Any]] = []
    default = "numba" if jit.AVAILABLE else "numpy"
    cases = [(n_envs, swaps, default) for n_envs in (64, 256) for swaps in (True, False)]
    if jit.AVAILABLE:
        cases.append((256, True, "numpy"))  # the numpy path, for the A/B
    for n_envs, swaps, kernels in cases:
        rate = statistics.median(agent_steps_per_s(n_envs, swaps, steps, r, kernels) for r in range(repeats))
        rows.append(
            {"n_envs": n_envs, "slots": n_envs * 10, "slot_swaps": swaps, "kernels": kernels, "agent_steps_per_s": rate}
        )
    write_text(
        args.out, json.dumps({"machine": machine(), "repeats": repeats, "steps": steps, "results": rows}, indent=2)
    )
    print(table(json.loads(args.out.read_text())))
    print(f"\nwritten to {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
