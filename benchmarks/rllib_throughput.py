"""RLlib's sampling throughput over our env with 0, 1 and 2 env runners, beside our SB3 vector env.

Random actions on ``paper_rect`` (10 robots), in one run: RLlib PPO's env runners (the new API
stack, ``ParallelPettingZooEnv``; with 0 runners the driver's local runner samples) each sample
``--steps`` env-steps (``EnvRunner.sample(num_timesteps=..., random_actions=True)``, the remote
ones at once), then ``CellularAntsVecEnv`` with 64 environments. Medians of ``--repeats``.
Writes ``benchmarks/results/rllib_throughput.json`` and prints a table.

    python benchmarks/rllib_throughput.py [--steps 2000] [--repeats 3]
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import sys
import time
from pathlib import Path
from typing import Any

os.environ.setdefault("OMP_NUM_THREADS", "1")

import numpy as np

RESULTS = Path(__file__).resolve().parent / "results" / "rllib_throughput.json"
ROBOTS = 10


def rllib_rate(runners: int, steps: int, repeats: int) -> float:
    """Env-steps per second of RLlib's env runners sampling random actions."""
    sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "baselines"))
    import train_rllib  # type: ignore[import-not-found]

    args = argparse.Namespace(scenario="mixed", num_env_runners=runners, batch=4000, epochs=1, seed=0)
    algo = train_rllib.build(args)
    group = algo.env_runner_group
    per_runner = steps if runners == 0 else max(1, steps // runners)

    def sample(runner: Any) -> int:
        episodes = runner.sample(num_timesteps=per_runner, random_actions=True)
        return sum(e.env_steps() for e in episodes)

    rates = []
    for _ in range(repeats):
        start = time.perf_counter()
        if runners == 0:
            done = sample(algo.env_runner)
        else:
            done = sum(group.foreach_env_runner(sample, local_env_runner=False))
        rates.append(done / (time.perf_counter() - start))
    algo.stop()
    return statistics.median(rates)


def vec_rate(steps: int, repeats: int) -> float:
    """Env-steps per second of ``CellularAntsVecEnv`` (64 environments of paper_rect)."""
    from cellular_ants_env.training.vec_env import CellularAntsVecEnv

    envs = 64
    venv = CellularAntsVecEnv("paper_rect", n_envs=envs, seed=0)
    venv.reset()
    actions = np.random.default_rng(0).integers(0, 9, size=(16, venv.num_envs))
    rates = []
    for _ in range(repeats):
        start = time.perf_counter()
        for k in range(steps // 10):
            venv.step(actions[k % 16])
        rates.append((steps // 10) * envs / (time.perf_counter() - start))
    return statistics.median(rates)


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--steps", type=int, default=2000, help="env-steps per measurement (default 2000)")
    parser.add_argument("--repeats", type=int, default=3)
    args = parser.parse_args()
    import ray
    import torch

    torch.set_num_threads(1)
    ray.init(num_cpus=3, include_dashboard=False, log_to_driver=False, configure_logging=False)
    rows: list[dict[str, Any]] = []
    try:
        for runners in (0, 1, 2):
            rate = rllib_rate(runners, args.steps, args.repeats)
            rows.append({"run": f"RLlib, {runners} env runner(s)", "env_steps_per_s": rate})
    finally:
        ray.shutdown()
    rows.append({"run": "CellularAntsVecEnv, 64 environments", "env_steps_per_s": vec_rate(args.steps, args.repeats)})
    for row in rows:
        row["agent_steps_per_s"] = float(row["env_steps_per_s"]) * ROBOTS
    from cellular_ants_env.files import write_text

    result = {"scenario": "paper_rect / mixed maps", "robots": ROBOTS, "rows": rows}
    write_text(RESULTS, json.dumps(result, indent=1))
    print(table(result))
    return 0


def table(result: dict[str, Any]) -> str:
    """The table of an ``rllib_throughput.json`` (the docs make theirs from the JSON with this)."""
    lines = ["| run | env-steps/s | agent-steps/s |", "|---|---:|---:|"]
    lines += [f"| {r['run']} | {r['env_steps_per_s']:,.0f} | {r['agent_steps_per_s']:,.0f} |" for r in result["rows"]]
    return "\n".join(lines)


if __name__ == "__main__":
    sys.exit(main())
