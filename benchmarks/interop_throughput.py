"""Throughput of our env through each MARL library's own PettingZoo route, random actions.

Every route steps ``paper_rect`` (10 robots) with random actions, through the library's API as
its documentation uses it: our ``ParallelEnv`` directly, our SB3 ``CellularAntsVecEnv``,
SuperSuit's vector env (into SB3's ``VecEnv``), TorchRL's ``PettingZooWrapper`` rollout, our
batched TorchRL env's rollout (``integrations.torchrl_env``),
Tianshou's ``Collector`` over our AEC form, and RLlib's env runner sampling through
``ParallelPettingZooEnv``. Torch runs on one thread (as the README's snippets set it). An
env-step moves every robot once; an agent-step is one robot's move. Needs the ``integrations``
extra; a library that is missing is reported as such. Writes
``benchmarks/results/interop_throughput.json`` and prints a Markdown table.

    python benchmarks/interop_throughput.py            # about 2 minutes
    python benchmarks/interop_throughput.py --quick    # a few seconds per route
"""

from __future__ import annotations

import argparse
import importlib.util
import json
import os
import statistics
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

import cellular_ants_env as ca
from cellular_ants_env.files import write_text
from cellular_ants_env.speed import api_seconds_per_step, machine

os.environ.setdefault("OMP_NUM_THREADS", "1")
RESULTS = Path(__file__).resolve().parent / "results" / "interop_throughput.json"
SCENARIO = "paper_rect"
ROBOTS = 10


def parallel_env_rate(steps: int) -> float:
    return 1.0 / api_seconds_per_step(SCENARIO, steps, 0)


def stepped_rate(vec: Any, envs: int, steps: int) -> float:
    """Env-steps/s of an SB3-style vector env of ``envs`` environments, random actions."""
    vec.reset()
    actions = np.random.default_rng(0).integers(0, 9, size=(64, vec.num_envs))
    rounds = max(1, steps // envs)
    start = time.perf_counter()
    for k in range(rounds):
        vec.step(actions[k % 64])
    return rounds * envs / (time.perf_counter() - start)


def vec_env_rate(steps: int) -> float:
    from cellular_ants_env.training.vec_env import CellularAntsVecEnv

    return stepped_rate(CellularAntsVecEnv(SCENARIO, n_envs=16, seed=0), 16, steps)


def supersuit_rate(steps: int) -> float:
    import supersuit as ss

    vec = ss.pettingzoo_env_to_vec_env_v1(ca.parallel_env(SCENARIO))
    return stepped_rate(ss.concat_vec_envs_v1(vec, 2, num_cpus=0, base_class="stable_baselines3"), 2, steps)


def torchrl_rate(steps: int) -> float:
    from torchrl.envs import PettingZooWrapper

    env = PettingZooWrapper(env=ca.parallel_env(SCENARIO))
    env.set_seed(0)
    start = time.perf_counter()
    rollout = env.rollout(max_steps=steps, break_when_any_done=False)  # random actions, resets as needed
    return int(rollout.batch_size[0]) / (time.perf_counter() - start)


def torchrl_batched_rate(steps: int) -> float:
    from cellular_ants_env.integrations.torchrl_env import CellularAntsTorchEnv

    envs = 16
    env = CellularAntsTorchEnv(SCENARIO, n_envs=envs, seed=0)
    env.rollout(5, break_when_any_done=False)  # warm-up
    rounds = max(1, steps // envs)
    start = time.perf_counter()
    env.rollout(max_steps=rounds, break_when_any_done=False)  # random actions, ended envs reset alone
    return rounds * envs / (time.perf_counter() - start)


def tianshou_rate(steps: int) -> float:
    from tianshou.algorithm.multiagent.marl import MultiAgentOffPolicyAlgorithm
    from tianshou.algorithm.random import MARLRandomDiscreteMaskedOffPolicyAlgorithm
    from tianshou.data import Collector, VectorReplayBuffer
    from tianshou.env import DummyVectorEnv, PettingZooEnv

    def make() -> PettingZooEnv:
        return PettingZooEnv(ca.env(SCENARIO))

    env = make()
    algorithm = MultiAgentOffPolicyAlgorithm(
        algorithms=[MARLRandomDiscreteMaskedOffPolicyAlgorithm(env.action_space) for _ in env.agents], env=env
    )
    collector: Any = Collector(algorithm, DummyVectorEnv([make]), VectorReplayBuffer(steps * ROBOTS + 10, 1))
    collector.reset()
    start = time.perf_counter()
    stats = collector.collect(n_step=steps * ROBOTS)  # one collector step is one robot's turn
    return stats.n_collected_steps / ROBOTS / (time.perf_counter() - start)


def rllib_rate(steps: int) -> float:
    import ray
    from ray.rllib.algorithms.ppo import PPOConfig
    from ray.rllib.env.wrappers.pettingzoo_env import ParallelPettingZooEnv
    from ray.tune.registry import register_env

    register_env("cellular_ants", lambda config: ParallelPettingZooEnv(ca.parallel_env(SCENARIO)))
    ray.init(num_cpus=2, include_dashboard=False, log_to_driver=False, ignore_reinit_error=True)
    try:
        config = (
            PPOConfig()
            .environment("cellular_ants")
            .multi_agent(policies={"shared"}, policy_mapping_fn=lambda agent_id, *args, **kwargs: "shared")
            .env_runners(num_env_runners=0)
        )
        algo = config.build_algo()
        runner = algo.env_runner
        runner.sample(num_timesteps=100, random_actions=True)  # warm-up
        start = time.perf_counter()
        episodes = runner.sample(num_timesteps=steps, random_actions=True)
        elapsed = time.perf_counter() - start
        sampled = sum(e.env_steps() for e in episodes)
        algo.stop()
    finally:
        ray.shutdown()
    return sampled / elapsed


ROUTES: tuple[tuple[str, str | None, Callable[[int], float]], ...] = (
    ("our ParallelEnv (dicts)", None, parallel_env_rate),
    ("our CellularAntsVecEnv (16 envs)", "stable_baselines3", vec_env_rate),
    ("SuperSuit -> SB3 VecEnv (2 envs)", "supersuit", supersuit_rate),
    ("TorchRL PettingZooWrapper rollout", "torchrl", torchrl_rate),
    ("our CellularAntsTorchEnv rollout (16 envs)", "torchrl", torchrl_batched_rate),
    ("Tianshou Collector (AEC form)", "tianshou", tianshou_rate),
    ("RLlib env runner sampling", "ray", rllib_rate),
)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--quick", action="store_true", help="short runs")
    parser.add_argument("--out", type=Path, default=RESULTS)
    args = parser.parse_args()
    try:
        import torch

        torch.set_num_threads(1)
    except ImportError:
        pass
    steps, repeats = (300, 1) if args.quick else (3000, 3)
    rows: list[dict[str, Any]] = []
    for label, module, fn in ROUTES:
        if module is not None and importlib.util.find_spec(module) is None:
            rows.append({"route": label, "missing": module})
            continue
        rate = statistics.median(fn(steps) for _ in range(repeats))
        rows.append({"route": label, "env_steps_per_s": rate, "agent_steps_per_s": rate * ROBOTS})
    result = {
        "scenario": SCENARIO,
        "robots": ROBOTS,
        "steps": steps,
        "repeats": repeats,
        "torch_threads": 1,
        "machine": machine(),
        "rows": rows,
    }
    write_text(args.out, json.dumps(result, indent=2))
    print(f"{SCENARIO}, {ROBOTS} robots, random actions, median of {repeats}:\n")
    print(table(result))
    print(f"\nwritten to {args.out}")


def table(result: dict[str, Any]) -> str:
    """The table of an ``interop_throughput.json`` (the docs make theirs from the JSON with this)."""
    lines = ["| route | env-steps/s | agent-steps/s |", "|---|---:|---:|"]
    for row in result["rows"]:
        if "missing" in row:
            lines.append(f"| {row['route']} | not installed ({row['missing']}) | |")
        else:
            lines.append(f"| {row['route']} | {row['env_steps_per_s']:,.0f} | {row['agent_steps_per_s']:,.0f} |")
    return "\n".join(lines)


if __name__ == "__main__":
    main()
