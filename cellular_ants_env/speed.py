"""Timing of env steps with random actions (the ``bench`` command and benchmarks/throughput.py)."""

from __future__ import annotations

import contextlib
import os
import platform
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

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
    infos: str = "fresh",
) -> float:
    """Seconds per env step through the ParallelEnv API (random actions, resets included);
    ``progress(k)`` is called after every ``PROGRESS_EVERY`` steps (its time is not counted);
    ``infos``: ``EnvConfig.infos``."""
    env = ca.parallel_env(scenario, slot_swaps=swaps, kernels=kernels, infos=infos)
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


def user_loop_seconds_per_step(scenario: str, steps: int, seed: int, infos: str = "fresh") -> float:
    """Seconds per env step through the ParallelEnv API in a loop as a user writes it: a new
    action dict drawn with ``rng.integers`` every step (its cost counted), in one episode long
    enough that no reset falls inside the timed steps."""
    env = ca.parallel_env(scenario, max_cycles=steps + 1, infos=infos)
    env.reset(seed=seed)
    agents = env.possible_agents
    rng = np.random.default_rng(seed)
    start = time.perf_counter()
    for _ in range(steps):
        env.step(dict(zip(agents, rng.integers(0, 9, len(agents)).tolist())))
        if not env.agents:  # every robot home by chance: a reset, counted
            env.reset()
    return (time.perf_counter() - start) / steps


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


def floor_seconds_per_step(scenario: str, steps: int, seed: int) -> float:
    """Seconds per step of a floor for the dict layer: what any ParallelEnv of this team must
    do at the least, with no simulation at all. It checks the action dict's keys and turns its
    values into an array (Python ints, bounds checked), and builds the five dicts: a fresh
    observation row per agent (views of a new array), rewards from a list, terminations and
    truncations, and a fresh info dict per agent with our info keys (a copy of a template, three
    values written). The same random actions and agent names as :func:`api_seconds_per_step`."""
    from cellular_ants_env.env.parallel import INFO_KEYS  # the env layer, for its keys only

    env = ca.parallel_env(scenario)
    agents, size = env.possible_agents, env.layout.size
    n = len(agents)
    rng = np.random.default_rng(seed)
    pool = [dict(zip(agents, row)) for row in rng.integers(0, 9, size=(64, n)).tolist()]
    names, keyed, all_false = set(agents), dict.fromkeys(agents), dict.fromkeys(agents, False)
    templates: list[dict[str, Any]] = [dict.fromkeys(INFO_KEYS, 0) for _ in agents]
    zeros, cells = [0.0] * n, [np.zeros(2, dtype=np.int64)] * n
    start = time.perf_counter()
    for k in range(steps):
        actions = pool[k % 64]
        if actions.keys() != names:
            raise ValueError("actions: wrong agents")
        values = list(map(actions.__getitem__, agents))
        if set(map(type, values)) != {int} or min(values) < 0 or max(values) > 8:
            raise ValueError("actions: not in 0..8")
        np.array(values, dtype=np.int64)
        observations = keyed.copy()
        observations.update(zip(agents, np.empty((n, size), dtype=np.float32)))
        rewards = keyed.copy()
        rewards.update(zip(agents, zeros))
        all_false.copy(), all_false.copy()  # terminations, truncations
        infos: dict[str, dict[str, Any]] = {}
        for agent, template, cell in zip(agents, templates, cells):
            infos[agent] = info = template.copy()
            info["cell"], info["collided"], info["action_mask"] = cell, False, cell
    return (time.perf_counter() - start) / steps


def machine() -> dict[str, Any]:
    """What a timing depends on, for a results file: Python, numpy, the platform, the CPU model
    and its caches (per core, from ``/sys``), the number of CPUs and the 1-minute load now.
    Figures from machines whose entries differ are not to be mixed."""
    return {
        "python": platform.python_version(),
        "numpy": np.__version__,
        "platform": platform.platform(),
        "cpu": cpu_model(),
        "caches": cpu_caches(),
        "cpus": os.cpu_count(),
        "load": os.getloadavg()[0],
    }


def describe_machine(facts: dict[str, Any]) -> str:
    """One line of a :func:`machine` record, for a results table ("" for an older record
    without the CPU model)."""
    if "cpu" not in facts:
        return ""
    caches = ", ".join(f"{k} {v}" for k, v in facts.get("caches", {}).items() if k in ("L2", "L3"))
    return f"machine: {facts['cpu']}{f' ({caches})' if caches else ''}, {facts['cpus']} CPUs, load {facts['load']:.1f}"


def cpu_model() -> str:
    """The CPU's model name (``/proc/cpuinfo``; elsewhere ``platform.processor()``)."""
    with contextlib.suppress(OSError):
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    return platform.processor()


def cpu_caches(root: Path = Path("/sys/devices/system/cpu/cpu0/cache")) -> dict[str, str]:
    """The caches of CPU 0, e.g. ``{"L1d": "32K", "L1i": "32K", "L2": "512K", "L3": "16384K"}``
    (empty where ``/sys`` does not say)."""
    caches: dict[str, str] = {}
    with contextlib.suppress(OSError):
        for index in sorted(root.glob("index*")):
            level, kind = (index / "level").read_text().strip(), (index / "type").read_text().strip()
            suffix = {"Data": "d", "Instruction": "i"}.get(kind, "")
            caches[f"L{level}{suffix}"] = (index / "size").read_text().strip()
    return caches
