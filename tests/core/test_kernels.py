"""Vectorised kernels against their loop references, and exact pheromone timing."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from cellular_ants_env.core.distance import (
    UNREACHABLE,
    component_labels,
    distance_field_reference,
    distance_fields,
)
from cellular_ants_env.core.kernels import (
    NO_CLAIM,
    first_claims,
    pheromone_levels,
    pheromone_levels_reference,
    pheromone_table,
    resolve_moves,
    resolve_moves_reference,
)


@pytest.mark.parametrize(("levels", "period"), [(10, 10), (3, 1), (1, 5), (4, 3)])
def test_pheromone_levels_agree_with_step_by_step_evaporation(levels: int, period: int) -> None:
    deposit = 7
    for now in range(deposit, deposit + levels * period + 5):
        expected = pheromone_levels_reference(deposit, now, period, levels)
        assert pheromone_levels(np.array([deposit]), now, period, levels)[0] == expected
        assert pheromone_table(levels, period)[min(now - deposit, levels * period)] == expected


def test_paper_evaporation_timing_is_exact() -> None:
    # L = 10, one level per 10 steps: level 10 for steps s..s+9, 9 for s+10..s+19, ..., 0 from s+100.
    deposit = 3
    levels = pheromone_levels(np.full(120, deposit), np.arange(deposit, deposit + 120), 10, 10)
    assert levels[:10].tolist() == [10] * 10
    assert levels[10:20].tolist() == [9] * 10
    assert levels[99] == 1
    assert levels[100:].tolist() == [0] * 20


@settings(max_examples=200, deadline=None)
@given(st.lists(st.tuples(st.integers(0, 12), st.booleans(), st.booleans()), min_size=0, max_size=30))
def test_resolve_moves_agrees_with_loop_reference(rows: list[tuple[int, bool, bool]]) -> None:
    target = np.array([r[0] for r in rows], dtype=np.int64)
    moving = np.array([r[1] for r in rows], dtype=bool)
    open_ = np.array([r[2] for r in rows], dtype=bool)
    moved, collided = resolve_moves(target, moving, open_)
    ref_moved, ref_collided = resolve_moves_reference(target.tolist(), moving.tolist(), open_.tolist())
    assert moved.tolist() == ref_moved
    assert collided.tolist() == ref_collided
    assert len(set(target[moved].tolist())) == len(moved)  # no two robots enter one cell


@pytest.mark.parametrize("count", [65, 300, 3000])
def test_resolve_moves_with_many_candidates_agrees_with_loop_reference(count: int) -> None:
    rng = np.random.default_rng(count)
    target = rng.integers(0, count, size=count)  # many shared targets
    moving, open_ = rng.random(count) < 0.8, rng.random(count) < 0.8
    scratch = np.full(count, NO_CLAIM, dtype=np.int64)
    moved, collided = resolve_moves(target, moving, open_, scratch)
    ref_moved, ref_collided = resolve_moves_reference(target.tolist(), moving.tolist(), open_.tolist())
    assert moved.tolist() == ref_moved and collided.tolist() == ref_collided
    assert (scratch == NO_CLAIM).all()  # the scratch array is left clean
    assert np.array_equal(resolve_moves(target, moving, open_)[0], moved)  # same without scratch


def test_first_claims_prefers_lower_positions() -> None:
    assert first_claims(np.array([5, 3, 5, 3, 9])).tolist() == [True, True, False, False, True]


@settings(max_examples=60, deadline=None)
@given(st.integers(0, 2**31 - 1))
def test_distance_fields_agree_with_bfs(seed: int) -> None:
    rng = np.random.default_rng(seed)
    free = rng.random((7, 9)) < 0.7
    sources = np.argwhere(free)[:3]
    if len(sources) == 0:
        return
    fields = distance_fields(free, sources)
    for k, (r, c) in enumerate(sources):
        assert np.array_equal(fields[k], distance_field_reference(free, (int(r), int(c))))
    labels = component_labels(free)
    for k, (r, c) in enumerate(sources):  # reachable exactly within the component
        same = (labels == labels[r, c]) & free
        assert np.array_equal(fields[k] != UNREACHABLE, same)
