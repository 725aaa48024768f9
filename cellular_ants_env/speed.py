"""Timing of env steps with random actions (the ``bench`` command and benchmarks/throughput.py)."""

from __future__ import annotations

import time
from collections.abc import Callable

import numpy as np

import cellular_ants_env as ca
from cellular_ants_env.backends.grid import GridBackend
from cellular_ants_env.config import EnvConfig
from cellular_ants_env.core.scenario import MAX_STEPS

#: Steps between two calls of ``api_seconds_per_step``'s ``progress``.
PROGRESS_EVERY = 1_000


def api_seconds_per_step(
    scenario: str,
    steps: int,
    seed: int,
    swaps: bool = True,
    kernels: str = "auto",
    progress: Callable[[int], None] | None = None,
) -> float:
    """Seconds per env step through the ParallelEnv API (random actions, resets included);
    ``progress(k)`` is called after every ``PROGRESS_EVERY`` steps (its time is not counted)."""
    env = ca.parallel_env(scenario, slot_swaps=swaps, kernels=kernels)
    env.reset(seed=seed)
    rng = np.random.default_rng(seed)
    pool = [
        dict(zip(env.possible_agents, row)) for row in rng.integers(0, 9, size=(64, len(env.possible_agents))).tolist()
    ]
    start = time.perf_counter()
    paused = 0.0
    for k in range(steps):
        if not env.agents:
            env.reset()
        row = pool[k % 64]
        env.step(row if len(env.agents) == len(row) else {a: row[a] for a in env.agents})
        if progress is not None and (k + 1) % PROGRESS_EVERY == 0:
            before = time.perf_counter()
            progress(k + 1)
            paused += time.perf_counter() - before
    return (time.perf_counter() - start - paused) / steps


def raw_seconds_per_step(scenario: str, steps: int, seed: int, swaps: bool = True, kernels: str = "auto") -> float:
    """Seconds per step of the raw simulation on integer arrays (B = 1, no resets)."""
    s = ca.get_scenario(scenario)
    config = EnvConfig(max_cycles=MAX_STEPS, slot_swaps=swaps, options={"kernels": kernels})
    sim = GridBackend([s], config)  # never truncates here
    sim.reset([s])
    pool = np.random.default_rng(seed).integers(0, 9, size=(64, 1, s.n_robots))
    start = time.perf_counter()
    for k in range(steps):
        sim.step(pool[k % 64])
    return (time.perf_counter() - start) / steps
