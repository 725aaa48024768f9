"""The harder procedural families of protocol 3: their grids, teams, episode lengths and obstacles."""

from __future__ import annotations

import itertools

import numpy as np
import pytest

import cellular_ants_env as ca
from cellular_ants_env.scenarios import FAMILIES
from cellular_ants_env.scenarios.procedural import (
    HARD_FAMILIES,
    KIND_FAMILIES,
    OOD_FAMILIES,
    PAPER_FAMILIES,
    VALIDATION_SEEDS,
)

SEEDS = [*range(1_000_000, 1_000_012), *range(3), VALIDATION_SEEDS.start]


def test_family_lists() -> None:
    lists = (PAPER_FAMILIES, HARD_FAMILIES, KIND_FAMILIES, OOD_FAMILIES)
    assert set().union(*lists) == set(FAMILIES)
    assert sum(len(x) for x in lists) == len(FAMILIES)  # disjoint
    for name in PAPER_FAMILIES:
        assert not FAMILIES[name].longer and FAMILIES[name].make(1_000_000).max_steps == 100


@pytest.mark.parametrize("name", HARD_FAMILIES + KIND_FAMILIES + OOD_FAMILIES)
def test_episodes_are_longer_by_the_documented_rule(name: str) -> None:
    for seed in SEEDS[:4] if FAMILIES[name].trainable else SEEDS[:2]:
        s = FAMILIES[name].make(seed)
        assert s.max_steps == max(100, 2 * s.makespan_lower_bound + 10)


def test_fixed_grids_and_teams() -> None:
    sizes = {"traps": (25, 33), "corridors": (25, 25), "mazes": (31, 25), "dense": (21, 25)}
    for name, (height, width) in sizes.items():
        for seed in SEEDS:
            s = FAMILIES[name].make(seed)
            assert (s.height, s.width, s.n_groups, s.group_size) == (height, width, 2, 5)
            assert [c for _, c in s.starts] == [6, 11, 16, 21, 26] if name == "traps" else [2, 7, 12, 17, 22]
            assert FAMILIES[name].fixed_shape


def test_large_and_teams_vary_within_their_ranges() -> None:
    large = [FAMILIES["large"].make(s) for s in SEEDS]
    assert all(40 <= s.height <= 96 and 60 <= s.width <= 96 and s.n_robots == 10 for s in large)
    assert all(3 <= len(s.obstacles) <= 8 for s in large)
    assert len({(s.height, s.width) for s in large}) > 5
    teams = [FAMILIES["teams"].make(s) for s in SEEDS]
    for s in teams:
        spacing = {b[1] - a[1] for a, b in zip(s.starts, s.starts[1:])}
        assert 5 <= s.group_size <= 9 and 2 <= s.n_groups <= 3 and len(spacing) == 1 and 2 <= spacing.pop() <= 5
        assert [g[0][0] for g in s.nests] == [s.height - 1 - g for g in range(s.n_groups)]
    assert {s.n_groups for s in teams} == {2, 3}


def test_dense_maps_fill_10_to_30_percent_of_the_obstacle_rows() -> None:
    for seed in SEEDS:
        s = FAMILIES["dense"].make(seed)
        band = s.static_mask[3:17]
        assert 0.05 <= band.mean() <= 0.35  # 10-30% drawn per cell, over 350 cells
        assert not s.static_mask[:3].any() and not s.static_mask[17:].any()


def test_traps_cup_some_robots_and_mazes_cross_the_map() -> None:
    for seed in SEEDS:
        trap = FAMILIES["traps"].make(seed)
        cols = [c for _, c in trap.starts]
        cupped = [c for c in cols if trap.static_mask[:, c].any()]  # the trap's bottom lies on their lines
        assert len(cupped) >= 2  # the three centre robots, the cup shifted by up to 2 cells, or all five
        maze = FAMILIES["mazes"].make(seed)
        walls = [r for r in range(maze.height) if maze.static_mask[r].sum() >= maze.width - 3]
        assert 2 <= len(walls) <= 4
        gaps = [np.flatnonzero(~maze.static_mask[r]) for r in walls]
        sides = ["east" if g.min() > maze.width // 2 else "west" for g in gaps]
        assert all(a != b for a, b in itertools.pairwise(sides))  # a serpentine: the gaps alternate


def test_an_env_draws_from_a_family_of_one_size_only() -> None:
    env = ca.parallel_env("traps")
    env.reset(seed=0)
    first = env.scenario.name
    env.reset(seed=1)
    assert env.scenario.name != first and env.scenario.name.startswith("traps/")
    for name in ("large", "teams"):
        with pytest.raises(ValueError, match=f"the maps of family '{name}' differ in size or team.*'{name}/<seed>'"):
            ca.parallel_env(name)
