"""The compiled grid step against the numpy path (the reference), step for step and bit for bit.

Both backends get the same actions (robots heading for their nests with some noise, so that
robots arrive, cross and swap slots, collide and wait for moving obstacles); after every step
every output and every state array, counter and episode metric must be equal, exactly.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import pytest

import cellular_ants_env as ca
from cellular_ants_env.backends.grid import GridBackend
from cellular_ants_env.config import EnvConfig
from cellular_ants_env.core import compiled
from cellular_ants_env.core.scenario import Scenario
from cellular_ants_env.layout import mask_bits
from cellular_ants_env.scenarios.procedural import FAMILIES
from cellular_ants_env.types import MOVES

pytestmark = pytest.mark.skipif(not compiled.AVAILABLE, reason="numba is not installed (the fast extra)")

ACTION_OF_STEP = {(int(dr), int(dc)): a for a, (dr, dc) in enumerate(MOVES.tolist())}
PRESETS = (
    "paper_rect",
    "paper_ellipse",
    "paper_dynamic",
    "webots_rect",
    "webots_circle",
    "webots_dynamic",
    "open_32x32_r100",
)


def heading_home(backend: GridBackend, rng: np.random.Generator, noise: float) -> np.ndarray:
    """``(B, N)`` actions: one step toward each robot's nest, a random action with probability ``noise``."""
    w = backend.world
    step = np.sign(w.nest_rc - w.robot_rc)
    actions = np.array([ACTION_OF_STEP[(int(r), int(c))] for r, c in step.reshape(-1, 2)]).reshape(w.batch, -1)
    noisy = rng.random(actions.shape) < noise
    return np.where(noisy, rng.integers(0, 9, size=actions.shape), actions)


def state(backend: GridBackend) -> dict[str, Any]:
    w, s = backend.world, backend.scoring
    return {
        "code": w.code, "deposit": w.deposit, "ints": w.ints, "status": w.status, "coords": w.coords,
        "neighbour": w.neighbour, "per_env": w.per_env, "movers": w.movers.block, "t_max": w.t_max,
        "next_release": w.next_release, "events": w.events, "link_events": w.link_events,
        "claims": w.claims, "collisions": s.collisions, "path_length": s.path_length,
        "formation_sum": s.formation_sum, "formation_steps": s.formation_steps, "remaining": s.remaining,
        "swapped": w.swapped if w.link_events else None,
    }  # fmt: skip


def assert_same(a: dict[str, Any], b: dict[str, Any], where: str) -> None:
    for key in a:
        x, y = a[key], b[key]
        if isinstance(x, np.ndarray) or isinstance(y, np.ndarray):
            assert x is not None and y is not None, f"{where}: {key}"
            assert x.dtype == y.dtype and np.array_equal(x, y), f"{where}: {key} differs\n{x}\n{y}"
        else:
            assert x == y, f"{where}: {key} {x!r} != {y!r}"


def run_both(scenarios: list[Scenario], steps: int, seed: int, noise: float = 0.3, **config: Any) -> int:
    """Step a compiled and a numpy backend side by side; returns how many steps swapped or arrived."""
    fast = GridBackend(scenarios, EnvConfig(kernels="numba", **config))
    slow = GridBackend(scenarios, EnvConfig(kernels="numpy", **config))
    assert fast.compiled and not slow.compiled
    obs_f, obs_s = fast.reset(scenarios), slow.reset(scenarios)
    assert np.array_equal(obs_f, obs_s)
    rng = np.random.default_rng(seed)
    eventful = 0
    for k in range(steps):
        actions = heading_home(slow, rng, noise)
        before = (slow.world.events, slow.world.link_events)
        rf, rs = fast.step(actions.copy()), slow.step(actions.copy())
        where = f"{scenarios[0].name} step {k}"
        for field in ("observations", "rewards", "terminated", "truncated", "done", "collided"):
            x, y = getattr(rf, field), getattr(rs, field)
            assert x.dtype == y.dtype and np.array_equal(x, y), f"{where}: {field}\n{x}\n{y}"
        assert (rf.terminated is fast.world.no_arrival) == (rs.terminated is slow.world.no_arrival), where
        assert rf.action_mask_bits is not None and rs.action_mask_bits is None
        masks = slow.layout.action_masks(
            rs.observations.reshape(-1, rs.observations.shape[-1]), slow.world.corner_cutting
        )
        assert np.array_equal(rf.action_mask_bits.reshape(-1), mask_bits(masks)), f"{where}: action masks"
        assert_same(state(fast), state(slow), where)
        for b in range(len(scenarios)):
            assert fast.episode_metrics(b) == slow.episode_metrics(b), where
        eventful += (slow.world.events, slow.world.link_events) != before
        finished = [b for b in range(len(scenarios)) if rs.done[b]]
        if finished:  # start new episodes there, as the vector env does
            fresh = [scenarios[(b + k) % len(scenarios)] for b in finished]
            assert np.array_equal(fast.reset_envs(finished, fresh), slow.reset_envs(finished, fresh))
    return eventful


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
        EnvConfig(kernels="jit")  # type: ignore[arg-type]
    monkeypatch.setattr(compiled, "AVAILABLE", False)
    with pytest.raises(ValueError, match=r"cellular-ants-env\[fast\]"):
        EnvConfig(kernels="numba")
    assert not GridBackend([ca.get_scenario("paper_rect")], EnvConfig()).compiled


def test_without_a_writable_cache_directory_the_kernel_compiles_uncached(monkeypatch: pytest.MonkeyPatch) -> None:
    from numba.core import caching

    def unwritable(self: Any) -> None:
        raise PermissionError("read-only")  # every cache directory, as on a read-only install with no home

    monkeypatch.setattr(caching._CacheLocator, "ensure_cache_path", unwritable)

    def add(a: int, b: int) -> int:
        return a + b

    with pytest.raises(RuntimeError, match="no locator"):
        numba_njit_cached(add)
    jitted = compiled._jit(add)
    assert jitted(2, 3) == 5 and jitted._cache.__class__.__name__ == "NullCache"


def numba_njit_cached(fn: Any) -> Any:
    import numba

    return numba.njit(cache=True)(fn)
