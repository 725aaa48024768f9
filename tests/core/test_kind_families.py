"""The kinds of maps of protocol 4: each family's grid and team, the feature that makes it
its kind (measured on the map, not restated from the generator), and the out-of-distribution
block that has no training maps."""

from __future__ import annotations

import numpy as np
import pytest

import cellular_ants_env as ca
from cellular_ants_env.core.distance import component_labels
from cellular_ants_env.registration import ENV_IDS
from cellular_ants_env.scenarios import FAMILIES
from cellular_ants_env.scenarios.procedural import KIND_FAMILIES, OOD_FAMILIES

HELDOUT = range(1_000_000, 1_000_010)


def maps(name: str) -> list[ca.Scenario]:
    return [FAMILIES[name].make(seed) for seed in HELDOUT]


@pytest.mark.parametrize("name", KIND_FAMILIES + OOD_FAMILIES)
def test_maps_are_deterministic_solvable_and_differ_by_seed(name: str) -> None:
    family = FAMILIES[name]
    first = maps(name)
    assert [s.to_ascii() for s in first] == [s.to_ascii() for s in maps(name)]
    assert len({s.to_ascii() for s in first}) == len(first)
    for s in first:
        s.check_reachable()  # every nest from its start, with corner cutting
        assert s.max_steps == max(100, 2 * s.makespan_lower_bound + 10)
        assert (s.height, s.width) == ((33, 33) if name == "labyrinths" else (27, 29))
    assert family.fixed_shape


def test_out_of_distribution_families_have_no_training_maps() -> None:
    for name in OOD_FAMILIES:
        family = FAMILIES[name]
        assert not family.trainable
        with pytest.raises(ValueError, match=f"{name} is an out-of-distribution family: it has no training maps"):
            family.make(0)
        with pytest.raises(ValueError, match="out-of-distribution family with no training maps to draw"):
            ca.parallel_env(name)
        assert not any(i.startswith(f"cellular_ants/{name}-") for i in ENV_IDS)
        ca.parallel_env(f"{name}/{family.heldout_seeds.start}").reset(seed=0)
    for name in KIND_FAMILIES:
        assert FAMILIES[name].trainable and any(i.startswith(f"cellular_ants/{name}-") for i in ENV_IDS)
        assert FAMILIES[name].make(0).name == f"{name}/0"


def _crossings(s: ca.Scenario) -> list[int]:
    """For each row between the starts and the nests, the free cells of the row."""
    return [int((~s.static_mask[r]).sum()) for r in range(3, s.height - 3)]


def test_bottlenecks_leave_one_cell_to_cross() -> None:
    for s in maps("bottlenecks"):
        assert min(_crossings(s)) == 1  # a row with a single open cell: the team passes one at a time


def test_rooms_walls_have_doors_of_one_or_two_cells() -> None:
    for s in maps("rooms"):
        rows = [r for r in range(3, s.height - 3) if s.static_mask[r].mean() > 0.7]
        assert len(rows) >= 3  # the floor's outer walls and at least one inner one
        for r in rows:
            free = np.flatnonzero(~s.static_mask[r])
            runs = np.split(free, np.flatnonzero(np.diff(free) > 1) + 1)
            assert all(1 <= len(run) <= 2 for run in runs if len(run)), (s.name, r)


def test_boxed_starts_leave_their_box_away_from_the_nests() -> None:
    for s in maps("boxed_starts"):
        start_row = s.starts[0][0]
        bottom = next(r for r in range(start_row + 1, s.height) if s.static_mask[r, 3:26].all())
        # the box's floor is solid under every start, so the way out goes up or sideways first
        assert all(s.static_mask[bottom, c] for _, c in s.starts)
        dist = s.nest_distances[0]
        assert dist[s.starts[0]] > s.nests[0][0][0] - start_row  # longer than straight down


def test_combs_pockets_are_dead_ends() -> None:
    for s in maps("combs"):
        labels = component_labels(~s.static_mask)
        assert len(np.unique(labels[labels >= 0])) == 1  # one open region: pockets, not islands
        # in a dead-end pocket, a step toward the nests (down) takes a robot farther from them
        dist = s.nest_distances[2].astype(np.int64)  # the middle robot's nest
        free = ~s.static_mask
        deeper = free[1:] & free[:-1] & (dist[1:] > dist[:-1])
        assert deeper.sum() >= 10, s.name


def test_caves_are_smoothed_rock() -> None:
    rock = [s.static_mask[3 : s.height - 3].mean() for s in maps("caves")]
    assert all(0.1 < r < 0.8 for r in rock)


def test_bays_hold_every_nest_between_walls() -> None:
    for s in maps("bays"):
        for group in s.nests:
            for r, c in group:
                assert s.static_mask[r, c - 1] and s.static_mask[r, c + 1]


def test_labyrinth_rings_enclose_the_nests() -> None:
    for s in maps("labyrinths"):
        assert s.n_groups == 1
        r, c = s.nests[0][0]
        # straight up from a nest, at least two ring walls are crossed
        assert s.static_mask[:r, c].sum() >= 2
        assert s.makespan_bound > r  # longer than the straight way


def test_leaky_diagonals_close_without_corner_cutting() -> None:
    tighter = 0
    for seed in range(1_000_000, 1_000_040):
        s = FAMILIES["diagonals"].make(seed)
        try:
            s.check_reachable(corner_cutting=False)
        except ValueError:
            tighter += 1
            continue
        tighter += bool((s.nest_distances_without_corners > s.nest_distances).any())
    assert tighter >= 10  # leaky walls matter when bodies cannot squeeze through corners
