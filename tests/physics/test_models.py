"""The e-puck models, the drive controller and the sensors, against loop references and
hand-worked cases."""

from __future__ import annotations

import numpy as np
import pymunk
import pytest

from cellular_ants_env.backends.physics.arena import Arena, row_runs
from cellular_ants_env.backends.physics.drive import drive_commands, drive_reference
from cellular_ants_env.backends.physics.epuck import (
    AXLE,
    MAX_WHEEL_SPEED,
    RADIUS,
    WHEEL_RADIUS,
    ground_grey,
    ground_value,
    ir_value,
    kernel_weights,
    wheel_limited,
)
from cellular_ants_env.backends.physics.sensors import (
    SEEN_VALUE,
    cast_rays,
    cast_rays_pymunk,
    ground_levels,
    ir_distance,
    ir_readings,
    moore_cells,
    moore_cells_reference,
    ray_angles,
    sense_cells,
)

N, NE, E, SE, S, SW, W, NW = 1, 2, 5, 8, 7, 6, 3, 0  # Moore indices (row-major 3x3)


def test_kernel_is_the_papers_with_the_typo_fixed() -> None:
    five = kernel_weights(np.radians([-20.0, -10.0, 0.0, 10.0, 20.0]))
    assert np.allclose(five, [0.0545, 0.2442, 0.4026, 0.2442, 0.0545], atol=5e-5)
    four = kernel_weights(np.radians([-15.0, -5.0, 5.0, 15.0]))
    assert np.allclose(four, [0.1345, 0.3655, 0.3655, 0.1345], atol=5e-5)


def test_ir_and_ground_tables() -> None:
    assert ir_value(0.0) == 4095 and ir_value(20.0) == pytest.approx(383.84) and ir_value(np.inf) == 67.19
    assert ir_value(25.0) == pytest.approx((383.84 + 234.93) / 2)
    grey = np.linspace(0, 1, 11)
    assert np.allclose(ground_grey(ground_value(grey)), grey)
    assert ground_value(1.0) == pytest.approx(899.4, abs=0.1) and ground_value(0.0) == pytest.approx(496.9, abs=0.1)
    distances = np.array([3.0, 17.5, 44.0, 61.0])
    assert np.allclose(ir_distance(ir_value(distances)), distances)
    assert np.isinf(ir_distance(np.array([SEEN_VALUE - 1.0]))).all()


def test_wheel_limits_keep_the_curvature() -> None:
    v, w = wheel_limited(np.array([300.0, 50.0, -300.0]), np.array([0.0, 10.0, 2.0]))
    left, right = (v - w * AXLE / 2) / WHEEL_RADIUS, (v + w * AXLE / 2) / WHEEL_RADIUS
    assert np.all(np.maximum(np.abs(left), np.abs(right)) <= MAX_WHEEL_SPEED + 1e-9)
    assert v[0] == pytest.approx(125.6) and w[1] / v[1] == pytest.approx(10.0 / 50.0)


def test_drive_matches_its_loop_reference_and_reverses() -> None:
    rng = np.random.default_rng(3)
    pose = np.column_stack([rng.uniform(0, 200, (200, 2)), rng.uniform(-9, 9, 200)])
    target = pose[:, :2] + rng.normal(0, 30, (200, 2))
    enabled = rng.random(200) > 0.1
    for got, want in zip(drive_commands(pose, target, enabled), drive_reference(pose, target, enabled)):
        assert np.allclose(got, want)
    # a target straight behind: reverse at once, no turn
    v, w = drive_commands(np.array([[0.0, 0.0, 0.0]]), np.array([[-20.0, 0.0]]), np.array([True]))
    assert v[0] < 0 and w[0] == pytest.approx(0.0)
    # a target to the side: turn in place first
    v, w = drive_commands(np.array([[0.0, 0.0, 0.0]]), np.array([[0.0, 20.0]]), np.array([True]))
    assert v[0] == 0 and w[0] != 0


def test_row_runs() -> None:
    mask = np.array([[1, 1, 0, 1], [0, 0, 0, 0], [0, 1, 1, 1]], dtype=bool)
    assert row_runs(mask) == [(0, 0, 2), (0, 3, 4), (2, 1, 4)]


def arena_with_robots(cell: float = 20.0) -> tuple[Arena, np.ndarray, np.ndarray]:
    """A 12 x 14 arena with two obstacles, a moving box, and five robots at random poses."""
    static = np.zeros((12, 14), dtype=bool)
    static[2:5, 3:6] = True
    static[8, 9:13] = True
    mover = np.zeros((12, 14), dtype=bool)
    mover[7:9, 1:3] = True
    arena = Arena(static, [(np.array([[0, 0], [0, 1]]), mover)], 5, cell)
    arena.settle_movers(np.array([1]))
    centres = np.array([[45.0, 40.0], [150.0, 120.0], [230.0, 60.0], [100.0, 200.0], [200.0, 205.0]])
    angles = np.array([0.3, -1.2, 2.0, 0.0, 3.0])
    arena.add_robots(np.arange(5), centres, angles)
    occupied = np.ones((14, 16), dtype=bool)
    occupied[1:-1, 1:-1] = static
    occupied[1:-1, 1:-1] |= np.roll(mover, 1, axis=1)  # the mover at track position 1
    return arena, centres, angles


def test_numpy_rays_match_pymunk_segment_queries() -> None:
    arena, centres, angles = arena_with_robots()
    occupied = np.ones((14, 16), dtype=bool)
    occupied[1:-1, 1:-1] = False
    occupied[3:6, 4:7] = True
    occupied[9, 10:14] = True
    occupied[8:10, 3:5] = True  # the mover moved one cell east
    rays = ray_angles(angles)
    got_d, got_robot = cast_rays(centres, rays, occupied, arena.cell)
    want_d, want_robot = cast_rays_pymunk(arena.space, centres, rays, np.arange(1, 6))
    assert np.isfinite(got_d).sum() > 20  # the test sees walls, obstacles and robots
    assert got_robot.any()
    assert np.array_equal(np.isfinite(got_d), np.isfinite(want_d))
    seen = np.isfinite(got_d)
    assert np.allclose(got_d[seen], want_d[seen], atol=1e-6)
    assert np.array_equal(got_robot, want_robot)


def test_kernel_cells_match_their_loop_reference() -> None:
    rng = np.random.default_rng(5)
    angles = ray_angles(rng.uniform(-4, 4, 30))
    value = ir_readings(np.where(rng.random((30, 36)) < 0.4, rng.uniform(0, 70, (30, 36)), np.inf), rng)
    hit_robot = rng.random((30, 36)) < 0.3
    for got, want in zip(
        moore_cells(angles, value, hit_robot, 300.0, 200.0),
        moore_cells_reference(angles, value, hit_robot, 300.0, 200.0),
    ):
        assert np.array_equal(got, want)


def test_a_wall_ahead_blocks_the_three_cells_toward_it() -> None:
    # a wall 10 mm below the body: the S row is blocked, the N row is free
    occupied = np.zeros((10, 10), dtype=bool)
    occupied[-1, :] = occupied[0, :] = occupied[:, 0] = occupied[:, -1] = True
    occupied[7, :] = True  # padded row 7 covers y in [120, 140)
    centre = np.array([[90.0, 120.0 - RADIUS - 10.0]])  # 36 mm or more from the frame elsewhere
    angles = ray_angles(np.array([0.4]))
    d, robot = cast_rays(centre, angles, occupied, 20.0)
    obstacle, robots = sense_cells(angles, ir_readings(d, None), robot, 20.0, 40.0)
    assert obstacle[0, [SW, S, SE]].all() and not obstacle[0, [NW, N, NE, E, W]].any()
    assert not robots[0].any()


def test_ground_sensors_read_the_trail_levels() -> None:
    pheromone = np.zeros((6, 6), dtype=np.int64)
    pheromone[1, 2], pheromone[2, 3], pheromone[3, 2] = 10, 4, 7
    centre = np.array([[50.0, 50.0]])  # cell (2, 2)
    sensed, true = ground_levels(centre, pheromone, 10, 20.0, None)
    assert sensed.tolist() == true.tolist() == [[0, 10, 0, 0, 0, 4, 0, 7, 0]]
    noisy, _ = ground_levels(np.repeat(centre, 200, axis=0), pheromone, 10, 20.0, np.random.default_rng(0))
    assert (noisy != true).mean() < 0.02  # the 5-sensor kernel averages the table's noise out


def test_space_queries_skip_the_robots_own_shape() -> None:
    arena, centres, _ = arena_with_robots()
    # from robot 1's centre toward robot 3 (80 mm below, 50 mm to the left): its own disc is
    # skipped by the group filter, robot 3's is hit
    start, end = tuple(centres[1]), tuple(centres[3])
    hit = arena.space.segment_query_first(start, end, 0.0, pymunk.ShapeFilter(group=2))
    assert hit is not None and arena.shape_robot.get(hit.shape) == 3
    own = arena.space.segment_query_first(start, end, 0.0, pymunk.ShapeFilter(group=99))
    assert own is not None and arena.shape_robot.get(own.shape) == 1  # without the filter: its own disc


def test_rays_meet_circles_and_ellipses_as_pymunk_does() -> None:
    ellipses = np.array([[150.0, 120.0, 40.0, 40.0], [110.0, 215.0, 50.0, 22.0]])  # a circle, an ellipse
    arena = Arena(np.zeros((14, 16), dtype=bool), [], 4, 20.0, ellipses)
    centres = np.array([[150.0, 40.0], [60.0, 120.0], [230.0, 200.0], [40.0, 230.0]])
    angles = np.array([1.0, -0.2, 2.5, 0.1])
    arena.add_robots(np.arange(4), centres, angles)
    occupied = np.ones((16, 18), dtype=bool)
    occupied[1:-1, 1:-1] = False
    rays = ray_angles(angles)
    got, _ = cast_rays(centres, rays, occupied, 20.0, ellipses)
    want, _ = cast_rays_pymunk(arena.space, centres, rays, np.arange(1, 5))
    assert np.isfinite(got).sum() >= 20
    both = np.isfinite(got) & np.isfinite(want)
    assert (np.isfinite(got) == np.isfinite(want)).mean() > 0.98  # grazing rays may differ
    assert np.abs(got[both] - want[both]).max() < 0.5  # the 64-gon against the true ellipse
