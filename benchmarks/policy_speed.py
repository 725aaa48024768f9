"""Decisions per second of the CA-rule policy for 10, 1,000 and 100,000 robots in one call.

The observations are real ones, recorded from CA-policy episodes on the paper's scenarios and
the procedural families (all rule families fire among them), tiled to the batch size; each
robot has its own memory row. Medians over repeats; writes
``benchmarks/results/policy_speed.json`` and prints a table.

    python benchmarks/policy_speed.py [--quick]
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

import cellular_ants_env as ca
from cellular_ants_env.files import write_text
from cellular_ants_env.policies import CARulePolicy
from cellular_ants_env.policies.rules import FAMILY_NAMES

RESULTS = Path(__file__).resolve().parent / "results" / "policy_speed.json"
SOURCES = ("paper_rect", "paper_dynamic", "rects/1000001", "moving/1000002")


def recorded_observations() -> tuple[ca.CellularAntsEnv, np.ndarray]:
    rows: list[np.ndarray] = []
    env = None
    for name in SOURCES:
        env = ca.parallel_env(name)
        policy = CARulePolicy(env, seed=0)
        obs, _ = env.reset(seed=0)
        while env.agents:
            rows.extend(obs[a] for a in env.agents)
            obs, *_ = env.step(policy.act({a: obs[a] for a in env.agents}))
    assert env is not None
    return env, np.stack(rows)


def table(result: dict[str, Any]) -> str:
    """The table of a ``policy_speed.json`` (the docs make theirs from the JSON with this)."""
    lines = ["| robots per call | time per call | decisions/s |", "|---:|---:|---:|"]
    lines += [
        f"| {r['robots']:,} | {r['seconds_per_call'] * 1e3:.3f} ms | {r['decisions_per_s']:,.0f} |"
        for r in result["results"]
    ]
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--quick", action="store_true", help="fewer repeats")
    parser.add_argument("--out", type=Path, default=RESULTS)
    args = parser.parse_args(argv)
    repeats = 3 if args.quick else 9
    env, pool = recorded_observations()
    rows: list[dict[str, Any]] = []
    for robots in (10, 1_000, 100_000):
        obs = pool[np.arange(robots) % len(pool)]
        policy = CARulePolicy(env, seed=0)
        memory_rows = np.arange(robots)
        policy.act_batch(obs, memory_rows)  # warm-up (and memory sized)
        calls = max(3, 20_000 // robots)
        times = []
        for _ in range(repeats):
            start = time.perf_counter()
            for _ in range(calls):
                policy.act_batch(obs, memory_rows)
            times.append((time.perf_counter() - start) / calls)
        median = statistics.median(times)
        fired = np.bincount(policy.family[:robots], minlength=len(FAMILY_NAMES))
        rows.append(
            {
                "robots": robots,
                "seconds_per_call": median,
                "decisions_per_s": robots / median,
                "families": dict(zip(FAMILY_NAMES, fired.tolist())),
            }
        )
    result = {"repeats": repeats, "observation_pool": len(pool), "results": rows}
    write_text(args.out, json.dumps(result, indent=2))
    print(table(result))
    print(f"\nwritten to {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
