"""Lower bounds that are bounds: the bottleneck assignment by hand and against every
assignment on random costs, the scenario's per-subgroup bound by hand, and every recorded
episode of the committed logs at or above its bound."""

from __future__ import annotations

import dataclasses
import itertools
import json
from functools import cache
from pathlib import Path

import numpy as np
import pytest

import cellular_ants_env as ca
from cellular_ants_env.core.assignment import bottleneck_assignment, has_perfect_matching
from cellular_ants_env.evaluation.log import open_text

RESULTS = Path(__file__).resolve().parents[2] / "benchmarks" / "results"
LOGS = ("episodes.jsonl", "learned_episodes.jsonl")


def test_bottleneck_by_hand() -> None:
    # identity: max(1, 9) = 9; swapped: max(4, 5) = 5; the bottleneck is 5
    assert bottleneck_assignment(np.array([[1, 4], [5, 9]])) == 5
    assert bottleneck_assignment(np.array([[7]])) == 7
    assert has_perfect_matching(np.array([[True, False], [True, True]]))
    assert not has_perfect_matching(np.array([[True, False], [True, False]]))
    with pytest.raises(ValueError, match="square, non-empty"):
        bottleneck_assignment(np.zeros((2, 3), dtype=np.int64))


@pytest.mark.parametrize("seed", range(60))
def test_bottleneck_is_the_best_of_every_assignment(seed: int) -> None:
    rng = np.random.default_rng(seed)
    n = int(rng.integers(1, 7))
    cost = rng.integers(0, int(rng.integers(2, 30)), size=(n, n))
    best = min(max(cost[i, p[i]] for i in range(n)) for p in itertools.permutations(range(n)))
    assert bottleneck_assignment(cost) == best


def test_a_swap_gives_a_bound_below_the_fixed_nests_bound() -> None:
    # a row of two: robot 0 at column 0 with its nest at column 6, robot 1 at column 1 with
    # its nest at column 2 (no walls: Chebyshev = geodesic steps). Fixed nests: max(6, 1) = 6.
    # After a swap robot 0 may take column 2 (2 steps) and robot 1 column 6 (5 steps): 5.
    s = ca.Scenario(name="swap", height=3, width=8, starts=((0, 0), (0, 1)), nests=(((2, 6), (2, 2)),), max_steps=30)
    assert s.makespan_lower_bound == 6
    assert s.start_nest_steps.tolist() == [[[6, 2], [5, 2]]]
    assert s.group_makespan_bounds == (5,) and s.makespan_bound == 5
    two = ca.Scenario(
        name="two",
        height=4,
        width=8,
        starts=((0, 0), (0, 1)),
        nests=(((3, 6), (3, 2)), ((2, 6), (2, 2))),
        release_interval=4,
        max_steps=40,
    )  # group 1 (released at 4): max over its best assignment of max(2 ... ) by hand below
    # group 0 from row 0 to row 3: costs [[6, 3], [5, 3]] -> 5; group 1 to row 2: [[6, 2], [5, 2]] -> 5, + 4
    assert two.group_makespan_bounds == (5, 9) and two.makespan_bound == 9


@cache
def _scenario(name: str) -> ca.Scenario:
    return ca.get_scenario(name)


def _records() -> list[dict[str, object]]:
    out = []
    for log in LOGS:
        with open_text(RESULTS / log) as handle:  # the log, or its packed copy
            out += [json.loads(line) for line in handle if line.strip()]
    return out


@pytest.mark.parametrize("seed", range(100))
def test_no_group_beats_its_bound_on_random_maps_with_swaps(seed: int) -> None:
    """Robots heading home with noise on random maps (unordered starts, several groups, walls,
    movers, slot swaps on): a group whose robots all arrive took at least its bound (about
    150 of the 100 maps' groups arrive whole)."""
    from cellular_ants_env.backends.grid import GridBackend
    from cellular_ants_env.config import EnvConfig
    from cellular_ants_env.types import ARRIVED
    from tests.core.random_worlds import heading_home, random_scenario

    rng = np.random.default_rng(seed)
    scenario = dataclasses.replace(random_scenario(rng), max_steps=120)
    backend = GridBackend([scenario], EnvConfig())
    backend.reset([scenario])
    for _ in range(scenario.max_steps):
        backend.step(heading_home(backend, rng, noise=0.3))
        if backend.done()[0]:
            break
    facts = backend.facts(0)
    for g, bound in enumerate(scenario.group_makespan_bounds):
        members = facts.group == g
        if (facts.status[members] == ARRIVED).all():
            assert facts.arrival_step[members].max() >= bound


@pytest.mark.slow
def test_no_recorded_episode_finishes_below_its_bound() -> None:
    """Over the committed logs: 0 of 26,250 finished episodes below the bound (1,102 are below
    the fixed-nests ``makespan_lower_bound``, most of them the planners' on maps with swaps)."""
    checked = 0
    for record in _records():
        scenario = _scenario(str(record["scenario"]))
        params = record.get("params") or {}
        if any(getattr(scenario, k) != v for k, v in params.items() if hasattr(scenario, k)):
            continue  # recorded on a map that has changed since (an older env version)
        bounds = scenario.group_makespan_bounds
        for group, bound in zip(record["groups"], bounds):  # type: ignore[call-overload]
            steps = group["arrival_steps"]
            if min(steps) >= 0:
                assert max(steps) >= bound, (record["policy"], record["scenario"], record["backend"], steps, bound)
                checked += 1
    assert checked > 30_000  # most of the logs' subgroups reached home
