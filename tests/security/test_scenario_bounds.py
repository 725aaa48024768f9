"""Scenario inputs that used to run for minutes, overflow or escape as tracebacks: moving-obstacle
tracks far off the grid or too long, periods and intervals beyond any episode, malformed
waypoints and shapes. Each is one ``ValueError`` naming the field, raised before anything per
position or per cell is built; a legal long track on a big map builds in its footprint's size."""

from __future__ import annotations

from typing import Any

import numpy as np
import pytest

import cellular_ants_env as ca
from cellular_ants_env.backends.base import estimate_bytes
from cellular_ants_env.core.geometry import MAX_TRACK, Ellipse, MovingObstacle, Rect, moving_cells
from cellular_ants_env.core.scenario import MAX_MOVER_CELLS, Scenario


def tiny(**kwargs: Any) -> Scenario:
    fields: dict[str, Any] = {"name": "t", "height": 5, "width": 5, "starts": ((0, 0),), "nests": (((4, 4),),)}
    fields.update(kwargs)
    return Scenario(**fields)


@pytest.mark.parametrize(
    ("make", "message"),
    [
        (lambda: MovingObstacle(Rect(2, 0, 1, 1), ((0, 10**6),)), r"lies more than 4096 cells"),
        (lambda: MovingObstacle(Rect(2, 0, 1, 1), ((0, 1),), period=2**70), r"period must be <= 10000000"),
        (lambda: MovingObstacle(Rect(2, 0, 1, 1), (5,)), r"integer pairs, got 5"),
        (lambda: MovingObstacle(Rect(2, 0, 1, 1), ((0, True),)), r"integer pairs"),
        (lambda: MovingObstacle(Rect(2, 0, 1, 1), "ab"), r"must hold at least one"),
        (lambda: MovingObstacle(Rect(2, 0, 1, 1), ((0, 4000), (0, 0)) * 20), r"track has 320,000 positions"),
        (lambda: Ellipse("0", 0, 1, 1), r"Ellipse.row must be a number, got '0'"),
        (lambda: Ellipse(0, 0, 10**400, 1), r"Ellipse.radius_rows must be a finite number, got an integer of 401"),
        (lambda: tiny(moving_obstacles=(MovingObstacle(Rect(2, 0, 1, 1), ((0, 4000),)),)), r"leaves the 5 x 5"),
        (lambda: tiny(moving_obstacles=(MovingObstacle(Rect(-1, 2, 2, 1), ((0, 1),)),)), r"leaves the 5 x 5"),
        (lambda: tiny(nests=(((4, 4),), ((4, 3),)), release_interval=10**30), r"release_interval must be <= 10000000"),
        (
            lambda: tiny(
                height=2048,
                width=2048,
                nests=(((2047, 2047),),),
                moving_obstacles=(MovingObstacle(Rect(100, 0, 1000, 1000), ((0, 1000),)),),
            ),
            r"2,000,000,000 cell positions, more than 16,777,216",
        ),
    ],
)
def test_bad_movers_and_bounds_are_one_line_naming_the_field(make: Any, message: str) -> None:
    with pytest.raises(ValueError, match=message) as err:
        make()
    assert "\n" not in str(err.value)


def test_the_track_length_is_counted_without_building_the_track() -> None:
    rng = np.random.default_rng(3)
    for _ in range(200):
        points = tuple((int(a), int(b)) for a, b in rng.integers(-6, 7, size=(int(rng.integers(1, 5)), 2)))
        for mode in ("bounce", "loop"):
            mover = MovingObstacle(Rect(0, 0, 1, 1), points, mode=mode)  # type: ignore[arg-type]
            assert mover.track_length() == len(mover.track())
    assert MAX_TRACK == 100_000


def test_footprints_are_cells_per_position_the_same_as_the_shape_moved() -> None:
    rng = np.random.default_rng(5)
    for _ in range(100):
        shape = Rect(int(rng.integers(2, 6)), int(rng.integers(2, 6)), int(rng.integers(1, 3)), int(rng.integers(1, 3)))
        if rng.random() < 0.5:
            shape = Ellipse(float(rng.integers(4, 7)), float(rng.integers(4, 7)), 1.5, 1.2)  # type: ignore[assignment]
        mover = MovingObstacle(shape, tuple((int(a), int(b)) for a, b in rng.integers(-2, 3, size=(2, 2))))
        track, cells = moving_cells(mover, 12, 12)
        base = np.argwhere(shape.mask(12, 12))
        for k, (dr, dc) in enumerate(track.tolist()):
            moved = np.zeros((12, 12), dtype=bool)
            moved[base[:, 0] + dr, base[:, 1] + dc] = True
            drawn = np.zeros((12, 12), dtype=bool)
            drawn[cells[k, :, 0], cells[k, :, 1]] = True
            assert np.array_equal(drawn, moved)


def test_a_legal_long_track_on_the_largest_map_builds_and_counts_in_the_memory_estimate() -> None:
    # a 1 x 1 mover walking 2,000 cells and back on a 2,048-side map: 4,000 positions of 1 cell
    mover = MovingObstacle(Rect(100, 0, 1, 1), ((0, 2000),))
    big = Scenario("t", 2048, 2048, ((0, 5),), (((2047, 2047),),), moving_obstacles=(mover,), max_steps=10_000)
    track, cells = big.moving_tracks[0]
    assert track.shape == (4000, 2) and cells.shape == (4000, 1, 2)
    plain = Scenario("t", 2048, 2048, ((0, 5),), (((2047, 2047),),), max_steps=10_000)
    assert estimate_bytes([big], geodesic=False) - estimate_bytes([plain], geodesic=False) == 4000 * 1 * 8
    assert big.swept()[100].sum() == 2001
    assert MAX_MOVER_CELLS == 2**24


def test_the_largest_open_map_builds_its_regions_at_once() -> None:
    scenario = ca.scenarios.get_scenario("open_2048x2048_r1")
    assert scenario.height == scenario.width == 2048  # the reachability check labelled 4M cells


@pytest.mark.parametrize(
    ("options", "message"),
    [
        ({"body_gap_mm": 1e6}, r"physics.body_gap_mm must be <= 100"),
        ({"ir_threshold_mm": 1e6}, r"physics.ir_threshold_mm must be <= 200"),
        ({"robot_threshold_mm": 1e6}, r"physics.robot_threshold_mm must be <= 200"),
        ({"dt": 1e-4, "step_seconds": 60}, r"= 600,000 substeps per CA step; at most 20,000"),
    ],
)
def test_physics_options_are_bounded_before_anything_is_built(options: dict[str, float], message: str) -> None:
    with pytest.raises(ValueError, match=message):
        ca.parallel_env("paper_rect", backend="physics", **options)


def test_an_automatic_step_length_is_bounded_in_substeps_when_the_cell_is_known() -> None:
    with pytest.raises(ValueError, match=r"11.9 / 0.0001 = 119,000 substeps per CA step \(cells of 1000 mm\)"):
        ca.parallel_env("paper_rect", backend="physics", dt=1e-4, cell_mm=1000)


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [({"n_envs": 10**7}, "n_envs must be <= 65536"), ({"n_envs": 2, "seed": -1}, "seed must be >= 0, got -1")],
)
def test_the_vector_env_checks_its_size_and_seed_first(kwargs: dict[str, int], message: str) -> None:
    from cellular_ants_env.training.vec_env import CellularAntsVecEnv

    with pytest.raises(ValueError, match=message):
        CellularAntsVecEnv("paper_rect", **kwargs)
