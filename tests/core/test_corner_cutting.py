"""The grid option ``corner_cutting``: a diagonal move between two obstacle cells."""

from __future__ import annotations

import numpy as np
import pytest

import cellular_ants_env as ca
from cellular_ants_env.core.distance import (
    UNREACHABLE,
    component_labels,
    distance_field_reference,
    distance_fields,
)
from cellular_ants_env.core.scenario import Scenario
from cellular_ants_env.policies import CARulePolicy
from cellular_ants_env.rollout import rollout

#: The robot at (1, 0) can reach its nest at (2, 1) in one diagonal step between the obstacles
#: at (1, 1) and (2, 0), or the long way round (right along row 0, down column 2, back left).
SQUEEZE = """
S..
.#.
#N.
"""


def test_distances_with_and_without_corner_cutting_golden() -> None:
    free = np.array([[1, 1, 1], [1, 0, 1], [0, 1, 1]], dtype=bool)
    nest = np.array([[2, 1]])
    cut = distance_fields(free, nest)[0]
    no_cut = distance_fields(free, nest, corner_cutting=False)[0]
    # by hand: with corners (1, 0) is one diagonal step from the nest (between (1, 1) and
    # (2, 0)); without, that step is closed and (1, 0) goes (0, 1) -> (1, 2) -> nest: 3 steps
    # ((0, 1) -> (1, 2) passes (0, 2), which is free, so it is no squeeze)
    assert cut.tolist() == [[2, 2, 2], [1, UNREACHABLE, 1], [UNREACHABLE, 0, 1]]
    assert no_cut.tolist() == [[3, 2, 2], [3, UNREACHABLE, 1], [UNREACHABLE, 0, 1]]
    for corner_cutting, field in ((True, cut), (False, no_cut)):
        assert np.array_equal(distance_field_reference(free, (2, 1), corner_cutting=corner_cutting), field)


def test_random_maps_match_the_reference_both_ways() -> None:
    rng = np.random.default_rng(0)
    for _ in range(20):
        free = rng.random((7, 9)) > 0.35
        source = tuple(int(v) for v in np.argwhere(free)[0])
        for corner_cutting in (True, False):
            fast = distance_fields(free, np.array([source]), corner_cutting=corner_cutting)[0]
            assert np.array_equal(fast, distance_field_reference(free, source, corner_cutting=corner_cutting))
            labels = component_labels(free, corner_cutting=corner_cutting)
            assert np.array_equal(labels[source] == labels, (fast != UNREACHABLE) & free) or not free[source]


@pytest.mark.parametrize("density", [0.2, 0.45, 0.6])
def test_regions_are_exactly_the_cells_a_search_reaches_from_each_cell(density: float) -> None:
    rng = np.random.default_rng(int(density * 100))
    for _ in range(8):
        free = rng.random((int(rng.integers(1, 9)), int(rng.integers(1, 11)))) > density
        cells = [tuple(int(v) for v in rc) for rc in np.argwhere(free)]
        for corner_cutting in (True, False):
            labels = component_labels(free, corner_cutting=corner_cutting)
            assert (labels[~free] == -1).all() and (labels[free] >= 0).all()
            firsts = [labels[c] for c in cells]  # row by row: ids appear in order 0, 1, ...
            assert list(dict.fromkeys(firsts)) == list(range(len(set(firsts))))
            for source in cells:
                reach = distance_field_reference(free, source, corner_cutting=corner_cutting) != UNREACHABLE
                assert np.array_equal(labels == labels[source], reach & free)


def test_a_squeeze_is_a_refused_move_without_corner_cutting() -> None:
    scenario = Scenario.from_ascii(SQUEEZE, n_groups=1)
    results = {}
    for corner_cutting in (True, False):
        env = ca.parallel_env(scenario, corner_cutting=corner_cutting, slot_swaps=False)
        env.reset(seed=0)
        env.step({"robot_0": 5})  # S: (0, 0) -> (1, 0)
        _, _, _, _, infos = env.step({"robot_0": 4})  # SE: (1, 0) -> (2, 1) between (1, 1) and (2, 0)
        results[corner_cutting] = (tuple(infos["robot_0"]["cell"].tolist()), infos["robot_0"]["collided"])
        mask = infos["robot_0"]["action_mask"]
        assert bool(mask[4]) is False  # on the nest now or still in front of the squeeze: see below
    assert results[True] == ((2, 1), False)
    assert results[False] == ((1, 0), True)


def test_the_mask_and_the_rules_know_the_squeeze() -> None:
    scenario = Scenario.from_ascii(SQUEEZE, n_groups=1)
    env = ca.parallel_env(scenario, corner_cutting=False)
    env.reset(seed=0)
    _, _, _, _, infos = env.step({"robot_0": 5})
    assert infos["robot_0"]["action_mask"][4] == 0  # SE would squeeze
    env = ca.parallel_env(scenario)
    env.reset(seed=0)
    _, _, _, _, infos = env.step({"robot_0": 5})
    assert infos["robot_0"]["action_mask"][4] == 1
    makespans = {}
    for corner_cutting in (True, False):
        env = ca.parallel_env(scenario, corner_cutting=corner_cutting)
        record = rollout(env, CARulePolicy(env, seed=0), 0)
        assert record.metrics["success"] and record.metrics["collisions"] == 0  # it never tries the squeeze
        makespans[corner_cutting] = record.metrics["makespan"]
    assert makespans[True] >= 2 and makespans[False] >= 3  # the shortest paths, by hand above


#: The greedy move from the start (SE, toward the nest) passes between (0, 2) and (1, 1).
GREEDY_SQUEEZE = """
.S#..
.#...
.....
....N
"""


def test_the_rules_do_not_try_a_squeeze_they_see() -> None:
    env = ca.parallel_env(Scenario.from_ascii(GREEDY_SQUEEZE, n_groups=1), corner_cutting=False)
    record = rollout(env, CARulePolicy(env, seed=0), 0)
    assert record.metrics["success"] and record.metrics["collisions"] == 0


def test_a_map_that_needs_a_squeeze_is_refused_without_corner_cutting() -> None:
    scenario = Scenario.from_ascii("S.#\n.#.\n#.N", n_groups=1)
    ca.parallel_env(scenario).reset(seed=0)  # fine with corner cutting
    with pytest.raises(ValueError, match=r"cannot be reached .* \(corner_cutting=False\)"):
        ca.parallel_env(scenario, corner_cutting=False)
    with pytest.raises(ValueError, match="corner_cutting must be one of True, False"):
        ca.parallel_env("paper_rect", corner_cutting="no")
