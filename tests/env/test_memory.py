"""The memory estimate the env checks ``memory_budget`` against holds to what numpy allocates.

``tracemalloc`` sees numpy's array buffers, so the memory an env holds after a reset and a
step is measured here, on maps large enough that the arrays, not Python's objects, are the cost:
the estimate must be within 10% of it, and the build's peak (the distance fields while they
are made, and the other transients) within 2.5x the estimate.
"""

from __future__ import annotations

import gc
import tracemalloc
from collections.abc import Callable
from typing import Any

import numpy as np
import pytest

import cellular_ants_env as ca
from cellular_ants_env.backends.base import estimate_bytes
from cellular_ants_env.training.vec_env import CellularAntsVecEnv


def _measure(build: Callable[[], Any]) -> tuple[int, int, Any]:
    gc.collect()
    tracemalloc.start()
    try:
        made = build()
        held, peak = tracemalloc.get_traced_memory()
    finally:
        tracemalloc.stop()
    return held, peak, made


def _parallel(name: str, **options: Any) -> Callable[[], Any]:
    def build() -> Any:
        env = ca.parallel_env(name, **options)
        env.reset(seed=0)
        env.step({a: 0 for a in env.agents})
        return env

    return build


@pytest.fixture(scope="module", autouse=True)
def _warm() -> None:
    """Import-time and first-call caches are not the env's memory: fill them first."""
    _parallel("open_64x64_r3")()


_RNG = np.random.default_rng(20261218)
#: open maps of random sizes and teams (geodesic progress where affordable), beyond the presets
_RANDOM = [
    f"open_{int(_RNG.integers(150, 400))}x{int(_RNG.integers(150, 400))}_r{int(_RNG.integers(1, 30))}" for _ in range(3)
]


@pytest.mark.parametrize(
    ("name", "options"),
    [
        ("open_512x512_r1", {}),
        ("open_256x256_r20", {}),
        ("open_128x128_r100", {}),
        ("open_512x512_r10", {"progress": "chebyshev"}),
        *[(name, {}) for name in _RANDOM],
    ],
)
def test_estimate_matches_what_a_parallel_env_holds(name: str, options: dict[str, Any]) -> None:
    held, peak, env = _measure(_parallel(name, **options))
    estimate = estimate_bytes([env.scenario], env.simulation.world.geodesic)
    assert 0.9 <= estimate / held <= 1.1, (name, held, estimate)
    assert peak <= 2.5 * estimate, (name, peak, estimate)


@pytest.mark.parametrize(("scenario", "n_envs", "low"), [("large/7", 16, 0.9), ("mazes", 32, 0.8)])
def test_estimate_matches_what_a_vector_env_holds(scenario: str, n_envs: int, low: float) -> None:
    """One map in every slot (its scenario shared) and a family's draws (one scenario each; on
    maps of 31 x 25 cells each scenario's Python objects, about 14 KB, are not in the estimate)."""

    def build() -> CellularAntsVecEnv:
        vec = CellularAntsVecEnv(scenario, n_envs=n_envs, seed=0)
        vec.reset()
        vec.step(np.zeros(vec.num_envs, dtype=np.int64))
        return vec

    held, peak, vec = _measure(build)
    estimate = estimate_bytes(vec.scenarios, vec.sim.world.geodesic)
    assert low <= estimate / held <= 1.1, (held, estimate)
    assert peak <= 2.5 * estimate, (peak, estimate)
