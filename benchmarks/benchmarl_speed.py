"""BenchMARL's MAPPO on a cellular-ants task: frames a second with the critic on the global state
and with the critic on every robot's observation (the budget a MAPPO baseline's training needs).

BenchMARL 1.5.2 lives in a virtualenv of its own (``docs/libraries.md``); run this there. Each
run trains MAPPO (BenchMARL's default configs, MLP actor and critic) for a few iterations on one
task, one torch thread, no evaluation or logging, and times the whole ``Experiment.run()``
(collection and training). A frame is one env step of every robot. Writes
``benchmarks/results/benchmarl_speed.json`` and prints a Markdown table.

    python benchmarks/benchmarl_speed.py            # mazes, 2 iterations of 2,000 frames a critic
    python benchmarks/benchmarl_speed.py --quick    # 1 iteration of 500 frames
"""

from __future__ import annotations

import argparse
import json
import os
import tempfile
import time
from pathlib import Path
from typing import Any

from cellular_ants_env.files import write_text
from cellular_ants_env.speed import machine

os.environ.setdefault("OMP_NUM_THREADS", "1")
RESULTS = Path(__file__).resolve().parent / "results" / "benchmarl_speed.json"
CRITICS = {"state": {"state_format": "global"}, "observations": {}}


def run(task_name: str, options: dict[str, Any], iterations: int, frames: int, envs: int) -> dict[str, Any]:
    """Train MAPPO ``iterations`` x ``frames`` frames on ``task_name`` with env ``options``; the timing."""
    from cellular_ants_env.integrations.benchmarl import CellularAntsTask, mappo, short_run

    with tempfile.TemporaryDirectory() as folder:
        task = getattr(CellularAntsTask, task_name.upper()).get_task(dict(options))
        experiment = mappo(task, short_run(folder, iterations, frames, envs))
        start = time.perf_counter()
        experiment.run()
        seconds = time.perf_counter() - start
        critic_keys = [str(k) for k in experiment.losses["robot"].critic_network.in_keys]
    return {
        "frames": int(experiment.total_frames),
        "seconds": seconds,
        "frames_per_s": experiment.total_frames / seconds,
        "critic_in_keys": critic_keys,
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--task", default="mazes", help="a CellularAntsTask member, lower case (default mazes)")
    parser.add_argument("--quick", action="store_true", help="1 iteration of 500 frames")
    parser.add_argument("--out", type=Path, default=RESULTS)
    args = parser.parse_args()
    import torch

    torch.set_num_threads(1)
    iterations, frames, envs = (1, 500, 2) if args.quick else (2, 2000, 10)
    rows = [{"critic": name, **run(args.task, options, iterations, frames, envs)} for name, options in CRITICS.items()]
    result = {
        "task": args.task,
        "iterations": iterations,
        "frames_per_batch": frames,
        "envs_per_worker": envs,
        "torch_threads": 1,
        "machine": machine(),
        "rows": rows,
    }
    write_text(args.out, json.dumps(result, indent=2))
    print(f"BenchMARL MAPPO on {args.task}, {iterations} iterations of {frames:,} frames, {envs} envs:\n")
    print(table(result))
    print(f"\nwritten to {args.out}")


def table(result: dict[str, Any]) -> str:
    """The table of a ``benchmarl_speed.json``."""
    lines = ["| critic reads | frames | seconds | frames/s |", "|---|---:|---:|---:|"]
    for row in result["rows"]:
        lines.append(f"| {row['critic']} | {row['frames']:,} | {row['seconds']:.0f} | {row['frames_per_s']:,.0f} |")
    return "\n".join(lines)


if __name__ == "__main__":
    main()
