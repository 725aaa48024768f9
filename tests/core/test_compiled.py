"""The compiled grid step against the numpy path (the reference), step for step and bit for bit.

Both backends get the same actions (robots heading for their nests with some noise, so that
robots arrive, cross and swap slots, collide and wait for moving obstacles); after every step
every output and every state array, counter and episode metric must be equal, exactly.
"""

from __future__ import annotations

import os
from typing import Any

import pytest

import cellular_ants_env as ca
from cellular_ants_env.backends.grid import GridBackend
from cellular_ants_env.config import EnvConfig, GridOptions
from cellular_ants_env.core import jit
from cellular_ants_env.scenarios.procedural import FAMILIES
from tests.core.random_worlds import run_both

pytestmark = pytest.mark.skipif(not jit.AVAILABLE, reason="numba is not installed (the fast extra)")

PRESETS = (
    "paper_rect",
    "paper_ellipse",
    "paper_dynamic",
    "webots_rect",
    "webots_circle",
    "webots_dynamic",
    "open_32x32_r100",
)


@pytest.mark.parametrize("swaps", [True, False])
@pytest.mark.parametrize("name", PRESETS)
def test_presets_match_the_numpy_step(name: str, swaps: bool) -> None:
    eventful = run_both([ca.get_scenario(name)], 150, seed=len(name), slot_swaps=swaps)
    assert eventful > 0  # the run did reach releases, arrivals or swaps


@pytest.mark.slow  # all ten families in batches: about 10 s (the presets and options run by default)
@pytest.mark.parametrize("family", sorted(FAMILIES))
def test_families_match_in_batches(family: str) -> None:
    spec = FAMILIES[family]
    maps = [spec.make(1_000_000 + k) for k in range(6)]
    if not spec.fixed_shape:  # sizes differ from map to map: one map per backend
        batches = [[m] for m in maps[:2]]
    else:  # one batch of maps; a batch shares its evaporation period
        batches = [[m for m in maps if m.evaporation_period == maps[0].evaporation_period]]
    for batch in batches:
        for swaps in (True, False):
            run_both(batch, 120, seed=3, slot_swaps=swaps, max_cycles=60)


def test_options_match_the_numpy_step() -> None:
    rect = ca.get_scenario("paper_rect")
    run_both([rect], 120, seed=5, radio_range=2)
    run_both([rect], 120, seed=6, progress="chebyshev")
    run_both([ca.get_scenario("paper_dynamic")], 120, seed=7, corner_cutting=False, noise=0.6)
    weights = {"progress": 0.7, "collision": 1.3, "formation": 0.2, "arrival": 2.5, "step": 0.03}
    run_both([rect, rect], 120, seed=8, rewards=weights, max_cycles=40)


def test_the_env_and_the_vector_env_take_the_kernel_by_default() -> None:
    env = ca.parallel_env("paper_rect")
    assert env.simulation.compiled  # type: ignore[attr-defined]
    env = ca.parallel_env("paper_rect", kernels="numpy")
    assert not env.simulation.compiled  # type: ignore[attr-defined]


def test_numba_is_refused_when_missing_and_bad_values_named(monkeypatch: pytest.MonkeyPatch) -> None:
    with pytest.raises(ValueError, match="kernels must be one of 'auto', 'numba', 'numpy'"):
        GridOptions(kernels="jit")  # type: ignore[arg-type]
    monkeypatch.setattr(jit, "AVAILABLE", False)
    with pytest.raises(ValueError, match=r"cellular-ants-env\[fast\]"):
        EnvConfig(options={"kernels": "numba"})
    assert not GridBackend([ca.get_scenario("paper_rect")], EnvConfig()).compiled


@pytest.mark.skipif(os.environ.get("NUMBA_DISABLE_JIT") == "1", reason="nothing is compiled or cached without the JIT")
def test_without_a_writable_cache_directory_the_kernel_compiles_uncached(monkeypatch: pytest.MonkeyPatch) -> None:
    from numba.core import caching

    def unwritable(self: Any) -> None:
        raise PermissionError("read-only")  # every cache directory, as on a read-only install with no home

    monkeypatch.setattr(caching._CacheLocator, "ensure_cache_path", unwritable)

    def add(a: int, b: int) -> int:
        return a + b

    with pytest.raises(RuntimeError, match="no locator"):
        numba_njit_cached(add)
    jitted = jit.jit(add)
    assert jitted(2, 3) == 5 and jitted._cache.__class__.__name__ == "NullCache"


def numba_njit_cached(fn: Any) -> Any:
    import numba

    return numba.njit(cache=True)(fn)
