"""Each stage of the compiled grid step against the same stage of the numpy path.

Two backends start from the same random scenario: one steps through the numpy path's stages
(``Scoring.begin``, ``World.resolve_moves``, ``begin_step``, ``_move``, ``swap_crossed``,
``advance_movers``, ``release``, ``Scoring.score``, ``Observer.observe``, the layout's action
masks), the other through the kernel's stages of the same names called one by one from
Python on the bundles of its arrays. After every stage the whole state is compared, so a
difference is reported with the name of the stage that made it.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import pytest

from cellular_ants_env.backends.grid import GridBackend
from cellular_ants_env.backends.grid import kernel as k
from cellular_ants_env.config import EnvConfig
from cellular_ants_env.core import jit
from cellular_ants_env.core.world import StepOutcome
from cellular_ants_env.layout import mask_bits
from cellular_ants_env.types import MOVE_LENGTHS, MOVES
from tests.core.random_worlds import heading_home, random_scenario, state

pytestmark = pytest.mark.skipif(not jit.AVAILABLE, reason="numba is not installed (the fast extra)")


def arrays(backend: GridBackend) -> dict[str, Any]:
    """Every state array of ``random_worlds.state`` (the latest swap aside: stages called one by
    one leave the world's Python bookkeeping alone; the stage test compares the swapped robots itself)."""
    return {k: v for k, v in state(backend).items() if isinstance(v, np.ndarray) and k != "swapped"}


class Staged:
    """The kernel's stages, one call each, over the arrays of a (numpy-configured) backend."""

    def __init__(self, backend: GridBackend) -> None:
        state = backend._kernel_state()
        self.cells, self.robots, self.envs, self.movers, self.sums, self.params = k.pack(*state)
        w = backend.world
        b, n = w.batch, w.n_robots
        self.out = k.Outputs(
            np.empty((b, n, backend.layout.size), dtype=np.float32), np.empty((b, n)), np.zeros((b, n), dtype=bool),
            np.zeros((b, n), dtype=bool), np.empty((b, n), dtype=np.int64), np.zeros(b, dtype=bool),
            np.zeros(b, dtype=bool),
        )  # fmt: skip
        self.start = k.StartOfStep(
            np.empty((b, n)), np.empty((b, n), dtype=bool), np.empty((b, n), dtype=np.int64),
            np.empty((b, n), dtype=np.int64), np.empty(b), np.empty(b, dtype=np.int64),
        )  # fmt: skip


def test_each_stage_matches_the_numpy_stage_on_random_scenarios() -> None:
    rng = np.random.default_rng(7)
    stages_seen: set[str] = set()
    steps = 0
    for case in range(24):
        scenario = random_scenario(rng, name=f"stages{case}")
        options = {"slot_swaps": bool(rng.random() < 0.8), "corner_cutting": bool(rng.random() < 0.5)}
        config = EnvConfig(options={"kernels": "numpy"}, radio_range=None if rng.random() < 0.5 else 2, **options)
        batch = [scenario] * int(rng.integers(1, 3))
        ref, fast = GridBackend(batch, config), GridBackend(batch, config)
        ref.reset(batch)
        fast.reset(batch)
        staged = Staged(fast)
        for step in range(30):
            if ref.done().all():
                break
            actions = heading_home(ref, rng, noise=float(rng.random()), stall=0.15)
            for stage in step_both(ref, staged, actions):
                where = f"{scenario!r} {options} step {step}: stage {stage}"
                assert_same(arrays(ref), arrays(fast), where)
                assert ref.world.t_max == staged.params.clock[k.P_T_MAX], where
                assert ref.world.next_release == staged.params.clock[k.P_NEXT_RELEASE], where
                stages_seen.add(stage)
            steps += 1
    assert steps > 400
    assert stages_seen == {
        "begin", "resolve_moves", "tick", "move_robots", "swap_crossed", "advance_movers", "release", "score",
        "observe", "action_masks",
    }  # fmt: skip


def step_both(ref: GridBackend, staged: Staged, actions: np.ndarray) -> Any:
    """Run the stages of one step on both; yield each stage's name after both ran it."""
    w, st, out = ref.world, staged, staged.out
    b, n = w.batch, w.n_robots
    actions = np.ascontiguousarray(actions, dtype=np.int64)
    was_active = ref.scoring.begin()
    k.begin(st.robots, st.start)
    assert np.array_equal(st.start.was_active, was_active), "stage begin: who is active"
    yield "begin"
    moved, entered, collided = w.resolve_moves(actions)
    out.collided[...] = False
    moved_k, entered_k = np.empty(b * n, dtype=np.int64), np.empty(b * n, dtype=np.int64)
    count = k.resolve_moves(actions, st.cells, st.robots, st.params, moved_k, entered_k, out.collided)
    assert np.array_equal(moved_k[:count], moved) and np.array_equal(entered_k[:count], entered), "resolve_moves"
    assert np.array_equal(out.collided.reshape(-1), collided), "stage resolve_moves: collisions"
    yield "resolve_moves"
    w.begin_step()
    k.tick(st.envs, st.params)
    yield "tick"
    headings = actions.reshape(-1)[moved]
    rc = w.robot_rc.reshape(-1, 2)[moved] + np.take(MOVES, headings, axis=0)
    arrived_now = w._move(moved, entered, rc, headings)
    out.arrived_now[...] = False
    any_arrival = k.move_robots(actions, count, moved_k, entered_k, st.cells, st.robots, st.envs, st.sums, out)
    ref.scoring.path_length.reshape(-1)[moved] += MOVE_LENGTHS[headings]  # the kernel adds it here
    assert np.array_equal(out.arrived_now, arrived_now), "stage move_robots: arrivals"
    yield "move_robots"
    arrived_now, swapped = w.swap_crossed(arrived_now)
    buffer = np.empty(b * n, dtype=np.int64)
    pairs = k.swap_crossed(st.robots, st.envs, st.params, buffer) if st.params.slot_swaps else 0
    swapped_k = buffer[: 2 * pairs]
    if pairs:
        any_arrival |= k.arrive_swapped(st.robots, st.envs, swapped_k, out)
    assert np.array_equal(swapped_k, swapped), "stage swap_crossed: the robots that swapped"
    assert np.array_equal(out.arrived_now, arrived_now), "stage swap_crossed: arrivals on new nests"
    yield "swap_crossed"
    w.advance_movers()
    k.advance_movers(st.cells, st.movers)
    yield "advance_movers"
    w.release()
    k.release(st.cells, st.robots, st.envs, st.params)
    yield "release"
    outcome = StepOutcome(moved, np.zeros(len(moved)), collided.reshape(b, n), arrived_now, swapped)
    rewards, truncated, done = ref.scoring.score(outcome, was_active)
    out.truncated[...] = False
    out.done[...] = False
    k.score(st.robots, st.envs, st.sums, st.params, st.start, swapped_k, bool(any_arrival), out)
    assert rewards.dtype == out.rewards.dtype and np.array_equal(rewards, out.rewards), "stage score: rewards"
    assert np.array_equal(truncated, out.truncated) and np.array_equal(done, out.done), "stage score: episode ends"
    yield "score"
    obs = ref.observer.observe(w)
    masks = mask_bits(ref.layout.action_masks(obs.reshape(b * n, -1), w.corner_cutting))
    k.observe(st.cells, st.robots, st.envs, st.params, out.obs, out.masks)
    assert np.array_equal(obs, out.obs), "stage observe"
    assert np.array_equal(masks, out.masks.reshape(-1)), "stage observe: the action masks of its pass"
    yield "observe"
    out.masks[...] = -1
    k.action_masks(out.obs, st.params, out.masks)
    assert np.array_equal(masks, out.masks.reshape(-1)), "stage action_masks"
    yield "action_masks"


def assert_same(a: dict[str, Any], b: dict[str, Any], where: str) -> None:
    for key in a:
        assert a[key].dtype == b[key].dtype and np.array_equal(a[key], b[key]), f"{where}: {key} differs"


def test_the_kernel_file_records_the_constants_it_compiles_in() -> None:
    # numba renews its cached kernel only when kernel.py changes: a constant of another module
    # (a cell bit, an observation offset, a table) or a compile option changed there must change
    # kernel.py too, or the cached code keeps the old value
    now = k.constants_fingerprint()
    assert now == k.CONSTANTS, (
        f"a value the kernel compiles in has changed: set CONSTANTS = {now!r} in "
        "cellular_ants_env/backends/grid/kernel.py (that renews numba's cache)"
    )
