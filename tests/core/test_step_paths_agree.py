"""The grid step's two paths (the compiled kernel and numpy) on inputs beyond the presets.

The regression cases are the two divergences found by hand: a crossed formation pair left
over (a chained crossing) on a step in which nobody moves, and starts that are not ordered
along the formation axis with a step whose only mover collides. The property test steps
random scenarios (``random_worlds``) with both paths and compares every output and every
state array after every step.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import pytest

import cellular_ants_env as ca
from cellular_ants_env.core import jit
from tests.core.random_worlds import random_scenario, run_both

pytestmark = pytest.mark.skipif(not jit.AVAILABLE, reason="numba is not installed (the fast extra)")

ROW = ca.Scenario(
    name="row", height=5, width=7, starts=((1, 2), (1, 3), (1, 4)),
    nests=(((4, 1), (4, 3), (4, 5)),), release_interval=0, max_steps=20,
)  # fmt: skip
CHAINED = [
    {"robot_0": 4, "robot_1": 0, "robot_2": 8},
    {"robot_0": 3, "robot_1": 0, "robot_2": 7},
    {"robot_0": 0, "robot_1": 0, "robot_2": 0},
]
UNORDERED = ca.Scenario(
    name="unordered", height=5, width=7, starts=((1, 4), (1, 2), (1, 3)),
    nests=(((4, 1), (4, 3), (4, 5)),), release_interval=0, max_steps=20,
)  # fmt: skip


def episode(scenario: ca.Scenario, steps: list[dict[str, int]], kernels: str) -> tuple[Any, ...]:
    env = ca.parallel_env(scenario, kernels=kernels)
    env.reset(seed=0)
    rewards: list[list[float]] = []
    for actions in steps:
        _, reward, *_, infos = env.step(actions)
        rewards.append([reward[a] for a in env.agents])
    metrics = env.episode_metrics()
    return metrics["swaps"], metrics["formation_error"], [infos[a]["slot"] for a in env.agents], rewards


@pytest.mark.parametrize("kernels", ["numba", "numpy"])
def test_a_pair_left_crossed_swaps_on_a_step_without_moves(kernels: str) -> None:
    # step 1: robot 0 goes south-east under robot 1, robot 2 south-west: 0 beyond 1, 1 beyond 2;
    # the chained pair (1, 2) waits; step 2 crosses further; step 3 nobody moves and the pair
    # still crossed swaps then (a crossed pair is a state, not a move)
    swaps, _, slots, _ = episode(ROW, CHAINED, kernels)
    assert (swaps, slots) == (2, [2, 0, 1])


@pytest.mark.parametrize("kernels", ["numba", "numpy"])
def test_unordered_starts_swap_on_the_first_step_whoever_moves(kernels: str) -> None:
    # slots 0, 1, 2 start in columns 4, 2, 3: the axis runs from slot 0 to the last slot,
    # westward, so slot 1 (column 2) is beyond slot 2 (column 3) from the start; the only
    # mover, robot 0, walks west into robot 2 and collides; the crossed pair swaps all the same
    swaps, _, slots, rewards = episode(UNORDERED, [{"robot_0": 7, "robot_1": 0, "robot_2": 0}], kernels)
    assert swaps == 1 and slots == [0, 2, 1]
    assert rewards == [[pytest.approx(-0.51), pytest.approx(-0.01), pytest.approx(-0.01)]]


def test_both_paths_agree_on_the_two_cases() -> None:
    for scenario, steps in ((ROW, CHAINED), (UNORDERED, [{"robot_0": 7, "robot_1": 0, "robot_2": 0}])):
        assert episode(scenario, steps, "numba") == episode(scenario, steps, "numpy")


@pytest.mark.parametrize("seed", range(20))
def test_random_scenarios_step_the_same_on_both_paths(seed: int) -> None:
    rng = np.random.default_rng(1000 + seed)
    for k in range(4):
        scenario = random_scenario(rng, name=f"random{seed}_{k}")
        options = {
            "slot_swaps": bool(rng.random() < 0.8),
            "corner_cutting": bool(rng.random() < 0.5),
            "progress": str(rng.choice(["geodesic", "chebyshev"])),
            "radio_range": None if rng.random() < 0.5 else int(rng.integers(1, 4)),
        }
        batch = [scenario] * int(rng.integers(1, 4))
        try:
            run_both(batch, 50, seed=seed * 10 + k, noise=float(rng.random()), stall=0.15, **options)
        except AssertionError as err:
            raise AssertionError(f"{scenario!r} with {options}: {err}") from None


@pytest.mark.parametrize("on_arrival", ["stay", "leave"])
def test_random_scenarios_give_the_same_dicts_through_the_env(on_arrival: str) -> None:
    rng = np.random.default_rng(77 if on_arrival == "stay" else 78)
    for k in range(6):
        scenario = random_scenario(rng, name=f"dicts{k}")
        envs = [ca.parallel_env(scenario, kernels=kernels, on_arrival=on_arrival) for kernels in ("numba", "numpy")]
        first = [env.reset(seed=k) for env in envs]
        assert first[0][0].keys() == first[1][0].keys()
        steps = 0
        while envs[0].agents:
            assert envs[0].agents == envs[1].agents
            actions = {a: int(rng.integers(0, 9)) for a in envs[0].agents}
            fast, slow = (env.step(dict(actions)) for env in envs)
            for got, want in zip(fast, slow):
                assert got.keys() == want.keys()
                for agent in got:
                    x, y = got[agent], want[agent]
                    if isinstance(x, np.ndarray):
                        assert np.array_equal(x, y), (k, steps, agent)
                    elif isinstance(x, dict):
                        assert x.keys() == y.keys() and all(np.array_equal(x[f], y[f]) for f in x), (k, steps, agent)
                    else:
                        assert x == y, (k, steps, agent)
            steps += 1
        assert envs[0].episode_metrics() == envs[1].episode_metrics()
