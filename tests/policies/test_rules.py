"""The rule tables: compiled lookups against loop references, and the paper's cases."""

from __future__ import annotations

import itertools

import numpy as np
import pytest

from cellular_ants_env.policies.rules import (
    DECISION_FACTS,
    DECISION_NAMES,
    DECISION_RULES,
    DECISION_TABLE,
    FAMILY_NAMES,
    FAMILY_TABLE,
    RING_NAMES,
    SCAN_TABLE,
    compile_decisions,
    compile_scan,
    scan_reference,
)

CLOCKWISE, COUNTER_CLOCKWISE = 0, 1


def ring(*names: str) -> list[bool]:
    """Blocked flags in ring order for the named blocked directions."""
    return [name in names for name in RING_NAMES]


def pattern_of(blocked: list[bool]) -> int:
    return sum(1 << k for k, b in enumerate(blocked) if b)


def test_scan_table_agrees_with_the_loop_reference_everywhere() -> None:
    for pattern, start, side in itertools.product(range(256), range(8), range(2)):
        blocked = [bool(pattern >> k & 1) for k in range(8)]
        assert SCAN_TABLE[pattern, start, side] == scan_reference(blocked, start, side)


@pytest.mark.parametrize(
    ("blocked", "start", "side", "move"),
    [
        # Fig. 9.5a / Table 9.1: heading N, bypassing right: NW and N obstacles, NE free -> NE
        (ring("NW", "N", "W"), "N", CLOCKWISE, "NE"),
        # Fig. 9.5b: N, NE and E obstacles: a robot bypassing left goes NW, one bypassing right SE
        (ring("N", "NE", "E"), "N", COUNTER_CLOCKWISE, "NW"),
        (ring("N", "NE", "E"), "N", CLOCKWISE, "SE"),
        # heading S toward an obstacle, right of centre (east): S and SE blocked -> E
        (ring("S", "SE", "SW"), "S", COUNTER_CLOCKWISE, "E"),
        (ring("S", "SE", "SW"), "S", CLOCKWISE, "W"),
        (ring(), "S", CLOCKWISE, "S"),  # nothing in the way: straight on
    ],
)
def test_avoidance_cases_of_the_paper(blocked: list[bool], start: str, side: int, move: str) -> None:
    got = SCAN_TABLE[pattern_of(blocked), RING_NAMES.index(start), side]
    assert RING_NAMES[got] == move


def test_fully_enclosed_robot_stays() -> None:
    assert SCAN_TABLE[255, 3, 0] == -1


def decision_reference(facts: list[int]) -> tuple[str, str]:
    for pattern, family, decision in DECISION_RULES:
        if all(ch == "*" or int(ch) == f for ch, f in zip(pattern, facts)):
            return family, decision
    raise AssertionError("no rule")


def test_decision_table_agrees_with_first_match_reference() -> None:
    for index in range(2 ** len(DECISION_FACTS)):
        facts = [(index >> i) & 1 for i in range(len(DECISION_FACTS))]
        family, decision = decision_reference(facts)
        assert FAMILY_NAMES[FAMILY_TABLE[index]] == family
        assert DECISION_NAMES[DECISION_TABLE[index]] == decision


@pytest.mark.parametrize(
    ("facts", "family", "decision"),
    [
        ({"obstacle_near": 1, "pheromone_ahead": 1}, "avoidance", "greedy_or_bypass"),  # obstacle first
        ({"pheromone_ahead": 1}, "pheromone", "aco"),
        ({"pheromone_ahead": 1, "near_nest": 1}, "formation", "greedy"),  # final approach: formation
        ({"neighbour_behind": 1}, "formation", "wait"),
        ({}, "formation", "greedy"),
        ({"bypassing": 1, "pheromone_ahead": 1}, "avoidance", "follow_wall"),
    ],
)
def test_flowchart_order(facts: dict[str, int], family: str, decision: str) -> None:
    index = sum(facts.get(name, 0) << i for i, name in enumerate(DECISION_FACTS))
    assert (FAMILY_NAMES[FAMILY_TABLE[index]], DECISION_NAMES[DECISION_TABLE[index]]) == (family, decision)


def test_bad_tables_are_rejected() -> None:
    with pytest.raises(ValueError, match="must be 5 of"):
        compile_decisions((("1*", "avoidance", "follow_wall"),))
    with pytest.raises(ValueError, match="undecided"):
        compile_decisions((("1****", "avoidance", "follow_wall"),))
    with pytest.raises(ValueError, match="must be 8 of"):
        compile_scan((("fx******", 0),))
    with pytest.raises(ValueError, match="undecided"):
        compile_scan((("f*******", 0),))
    assert np.array_equal(compile_scan(), SCAN_TABLE)
