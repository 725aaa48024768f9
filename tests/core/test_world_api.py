"""The world's public step API (what a backend that decides its own moves calls) and its
queries, against values worked out by hand on tiny maps."""

from __future__ import annotations

import numpy as np

from cellular_ants_env.core.geometry import MovingObstacle, Rect
from cellular_ants_env.core.scenario import Scenario
from cellular_ants_env.core.world import MOVER, NEST, ROBOT, WALL, World
from cellular_ants_env.types import ACTIVE, ARRIVED, WAITING

# one robot from (0, 0) to its nest (2, 2); an obstacle at (0, 1)
TINY = "S#.\n...\n..N"


def tiny_world(**params: int) -> World:
    return World([Scenario.from_ascii(TINY, n_groups=1, **params)])


def flat(world: World, r: int, c: int, b: int = 0) -> int:
    return int(world.grid_base[b] + world.to_flat((r, c)))


def test_paper_state_codes_every_kind_of_cell() -> None:
    world = tiny_world(levels=3, evaporation_period=1)
    # codes for 1 robot and 3 levels: robot 1, pheromone k -> 1 + k, obstacle 5, nest 6
    assert world.paper_state().tolist() == [[1, 5, 0], [0, 0, 0], [0, 0, 6]]
    world.step(np.array([[5]]))  # S: (0, 0) holds level 3 from now
    assert world.paper_state().tolist() == [[4, 5, 0], [1, 0, 0], [0, 0, 6]]
    world.step(np.array([[0]]))
    assert world.paper_state()[0, 0] == 3  # one level a step
    world.step(np.array([[4]]))  # SE to (2, 1); (1, 0) level 3, (0, 0) level 1
    assert world.paper_state().tolist() == [[2, 5, 0], [4, 0, 0], [0, 1, 6]]
    world.step(np.array([[3]]))  # E onto the nest: the robot's code wins over the nest's
    assert world.paper_state().tolist() == [[0, 5, 0], [3, 0, 0], [0, 4, 1]]
    assert world.occupants().tolist() == [[[0, 0, 0], [0, 0, 0], [0, 0, 1]]]
    assert world.status.tolist() == [[ARRIVED]] and world.arrival_step.tolist() == [[4]]


def test_move_robots_takes_any_distance_marks_the_cell_left_and_arrives_on_the_nest() -> None:
    world = tiny_world()
    world.begin_step()
    arrived, swapped = world.move_robots(np.array([0]), np.array([flat(world, 2, 1)]), np.array([4]))
    assert world.robot_rc.tolist() == [[[2, 1]]] and world.heading.tolist() == [[4]]
    assert world.position.tolist() == [[flat(world, 2, 1)]] and not arrived.any() and len(swapped) == 0
    assert world.flags(ROBOT, np.array([flat(world, 2, 1), flat(world, 0, 0)])).tolist() == [True, False]
    assert world.pheromone()[0, 0, 0] == world.levels  # the start cell was left
    world.begin_step()
    arrived, _ = world.move_robots(np.array([0]), np.array([flat(world, 2, 2)]), np.array([3]))
    assert arrived.tolist() == [[True]] and world.status.tolist() == [[ARRIVED]] and world.arrival_step[0, 0] == 2


def test_mark_trail_marks_now_except_under_robots() -> None:
    world = tiny_world(levels=3, evaporation_period=1)
    world.begin_step()
    world.begin_step()  # step 2
    world.mark_trail(np.array([flat(world, 1, 1), flat(world, 0, 0)]))  # (0, 0) holds the robot
    assert world.deposit[flat(world, 1, 1)] == 2 and world.pheromone()[0].tolist() == [[0, 0, 0], [0, 3, 0], [0, 0, 0]]


def test_flags_read_the_cell_bits() -> None:
    world = tiny_world()
    cells = np.array([flat(world, 0, 1), flat(world, 2, 2), flat(world, 0, 0), flat(world, 1, 1), 0])
    assert world.flags(WALL, cells).tolist() == [True, False, False, False, True]  # index 0: the frame
    assert world.flags(NEST, cells).tolist() == [False, True, False, False, False]
    assert world.flags(ROBOT | NEST, cells).tolist() == [False, True, True, False, False]
    assert world.flags(MOVER).sum() == 0


def test_movers_wait_for_blocked_cells_and_releases_for_blocked_starts() -> None:
    # a one-cell mover at (2, 0) sweeping east, a cell a step; two subgroups of two robots on the
    # same starts, the second released at step 2
    mover = MovingObstacle(Rect(2, 0, 1, 1), waypoints=((0, 2),), period=1)
    text = "S...S\n.....\n.....\n.....\nN...N"
    world = World([Scenario.from_ascii(text, n_groups=2, moving_obstacles=(mover,), release_interval=2)])
    assert world.flags(MOVER, np.array([flat(world, 2, 0)])).tolist() == [True]
    blocked = np.zeros(world.code.size, dtype=bool)
    blocked[flat(world, 2, 1)] = True
    go, nxt = world.plan_movers(blocked)
    assert go.tolist() == [[False]]  # its next cell is blocked (e.g. near a body): it waits
    go, nxt = world.plan_movers()
    assert go.tolist() == [[True]] and nxt.tolist() == [[1]]
    world.apply_movers(go, nxt)
    assert world.flags(MOVER, np.array([flat(world, 2, 0), flat(world, 2, 1)])).tolist() == [False, True]

    world.step(np.array([[5, 5, 0, 0]]))  # step 1: robots 0 and 1 leave the starts
    world.begin_step()  # step 2: robots 2 and 3 are due
    world.release(np.array([[False, False, True, False]]))  # robot 2's start is blocked (by a body, say)
    assert world.status.tolist() == [[ACTIVE, ACTIVE, WAITING, ACTIVE]]
    world.begin_step()
    world.release()  # robot 2 tries again every step
    assert world.status.tolist() == [[ACTIVE] * 4] and world.robot_rc[0, 2].tolist() == [0, 0]


def test_each_environment_of_a_batch_marks_pheromone_with_its_own_clock() -> None:
    scenario = Scenario.from_ascii(TINY, n_groups=1, levels=3, evaporation_period=1)
    world = World([scenario, scenario])
    world.step(np.array([[0], [0]]))
    world.reset_envs([1], [scenario])  # env 1 starts again: env 0 is at step 1, env 1 at step 0
    world.step(np.array([[5], [5]]))  # both robots S
    assert world.t.tolist() == [2, 1]
    assert world.deposit[flat(world, 0, 0, 0)] == 2 and world.deposit[flat(world, 0, 0, 1)] == 1
    assert world.pheromone()[:, 0, 0].tolist() == [3, 3]


def test_resetting_several_environments_of_a_batch_at_once_lays_each_out_afresh() -> None:
    a = Scenario.from_ascii("S.S\n...\n.#.\nN.N", n_groups=1, levels=3, evaporation_period=2)
    b = Scenario.from_ascii("S.S\n#..\n...\nN.N", n_groups=1, levels=3, evaporation_period=2)
    world = World([a, a, a])
    for _ in range(2):
        world.step(np.array([[5, 5], [5, 5], [5, 5]]))  # everybody S twice
    world.reset_envs([0, 2], [b, a])
    fresh = {0: World([b]), 2: World([a])}
    cells = world.cells_per_grid
    for env, alone in fresh.items():
        grid = slice(env * cells, (env + 1) * cells)
        assert np.array_equal(world.code[grid], alone.code) and np.array_equal(world.deposit[grid], alone.deposit)
        assert np.array_equal(world.position[env] - env * cells, alone.position[0])
        assert np.array_equal(world.coords[:, env], alone.coords[:, 0]) and world.t[env] == 0
        assert np.array_equal(world.geodesic_to_nest()[env], alone.geodesic_to_nest()[0])
    assert world.t[1] == 2 and world.robot_rc[1].tolist() == [[2, 0], [2, 2]]  # env 1 goes on
    world.step(np.array([[5, 5], [5, 5], [5, 5]]))
    assert world.robot_rc[:, :, 0].tolist() == [[0, 1], [3, 3], [1, 1]]  # env 0: robot 0 blocked by b's wall
