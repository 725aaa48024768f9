"""Random scenarios and actions, and a side-by-side run of the grid step's two paths.

Beyond the presets and families: unordered starts, starts in several rows, teams of one to
four subgroups, random static cells, moving obstacles that pass beside the start and nest
cells, release intervals of 0 (everyone at once) to a few steps, short episodes.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from cellular_ants_env.backends.grid import GridBackend
from cellular_ants_env.config import EnvConfig
from cellular_ants_env.core.geometry import MovingObstacle, Rect
from cellular_ants_env.core.scenario import Scenario
from cellular_ants_env.layout import mask_bits
from cellular_ants_env.types import MOVES

ACTION_OF_STEP = {(int(dr), int(dc)): a for a, (dr, dc) in enumerate(MOVES.tolist())}


def random_scenario(rng: np.random.Generator, name: str = "random") -> Scenario:
    """A valid random scenario (drawn again until the constructor accepts it)."""
    for _ in range(200):
        h, w = int(rng.integers(4, 13)), int(rng.integers(4, 13))
        size, groups = int(rng.integers(1, 6)), int(rng.integers(1, 4))
        cells = [(int(r), int(c)) for r in range(h) for c in range(w)]
        if size * (groups + 1) + 2 > len(cells):
            continue
        order = rng.permutation(len(cells))
        if rng.random() < 0.5:  # anywhere: unordered, in several rows
            picked = [cells[k] for k in order[: size * (groups + 1)]]
        else:  # a row of starts (in a random order half the time), the nests anywhere else
            row = int(rng.integers(0, h))
            cols = sorted(rng.choice(w, size=min(size, w), replace=False).tolist())
            if rng.random() < 0.5:
                cols = rng.permutation(cols).tolist()
            starts = [(row, int(c)) for c in cols]
            rest = [cells[k] for k in order if cells[k] not in starts]
            picked = starts + rest[: len(starts) * groups]
            size = len(starts)
        starts, nests = picked[:size], picked[size:]
        used = set(picked)
        free = [c for c in cells if c not in used]
        density = rng.random() * 0.3
        walls = tuple(c for c in free if rng.random() < density)
        movers = []
        for _ in range(int(rng.integers(0, 3))):
            r, c = int(rng.integers(0, h)), int(rng.integers(0, w))
            points = tuple((int(rng.integers(-3, 4)), int(rng.integers(-3, 4))) for _ in range(int(rng.integers(1, 3))))
            mode = str(rng.choice(["bounce", "loop"]))
            movers.append(MovingObstacle(Rect(r, c, 1, 1), points, period=int(rng.integers(1, 3)), mode=mode))
        try:
            return Scenario(
                name=name, height=h, width=w, starts=tuple(starts),
                nests=tuple(tuple(nests[g * size : (g + 1) * size]) for g in range(groups)),
                obstacle_cells=walls, moving_obstacles=tuple(movers),
                release_interval=int(rng.integers(0, 4)), levels=int(rng.integers(1, 6)),
                evaporation_period=int(rng.integers(1, 4)), max_steps=int(rng.integers(8, 40)),
            )  # fmt: skip
        except ValueError:
            continue
    raise AssertionError("no valid random scenario in 200 draws")


def heading_home(backend: GridBackend, rng: np.random.Generator, noise: float, stall: float = 0.0) -> np.ndarray:
    """``(B, N)`` actions: one step toward each robot's nest, a random action with probability
    ``noise``; with probability ``stall`` a whole step in which every robot stays."""
    w = backend.world
    if rng.random() < stall:
        return np.zeros((w.batch, w.n_robots), dtype=np.int64)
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


def run_both(
    scenarios: list[Scenario], steps: int, seed: int, noise: float = 0.3, stall: float = 0.0, **config: Any
) -> int:
    """Step a compiled and a numpy backend side by side; returns how many steps swapped or arrived."""
    fast = GridBackend(scenarios, EnvConfig(options={"kernels": "numba"}, **config))
    slow = GridBackend(scenarios, EnvConfig(options={"kernels": "numpy"}, **config))
    assert fast.compiled and not slow.compiled
    obs_f, obs_s = fast.reset(scenarios), slow.reset(scenarios)
    assert np.array_equal(obs_f, obs_s)
    rng = np.random.default_rng(seed)
    eventful = 0
    for k in range(steps):
        actions = heading_home(slow, rng, noise, stall)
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
