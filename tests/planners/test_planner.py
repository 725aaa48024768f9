"""The centralised planner: the space-time search's move model by hand, plans the env carries
out without one refused move on random maps, and the yardstick figures on every family."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

import cellular_ants_env as ca
from cellular_ants_env.evaluation.registry import CENTRALISED, POLICIES
from cellular_ants_env.planners import PIBTPolicy, PlannerPolicy
from cellular_ants_env.planners.prioritized import Task, plan_all
from cellular_ants_env.planners.spacetime import Reservations, SpaceTimeMap, search
from cellular_ants_env.rollout import rollout
from cellular_ants_env.scenarios.procedural import FAMILIES
from tests.core.random_worlds import random_scenario


def corridor(width: int) -> tuple[SpaceTimeMap, int]:
    """A 1-row corridor of ``width`` cells as a padded grid (cells 1..width of row 1)."""
    pw = width + 2
    open_cells = np.zeros(3 * pw, dtype=bool)
    open_cells[pw + 1 : pw + 1 + width] = True
    return SpaceTimeMap(open_cells, pw), pw


def test_a_robot_may_not_follow_another_into_the_cell_it_leaves() -> None:
    grid, pw = corridor(6)
    cell = [pw + 1 + c for c in range(6)]
    ahead = Reservations()
    ahead.add(0, [cell[1], cell[2], cell[3]], hold=True)  # A: east every step from cell 1, then stays on 3
    zero = np.zeros(3 * pw, dtype=np.int32)
    # B on cell 0 to cell 2, by hand: cell 1 is A's at time 0, so B may not enter it at step 1
    # (it would follow A into the cell A leaves); it enters at step 2 (A left at step 1), and
    # cell 2 at step 3 (A stood there at time 1 and left at step 2)
    assert search(grid, ahead, cell[0], 0, cell[2], zero, horizon=10, budget=1000) == [
        cell[0],
        cell[0],
        cell[1],
        cell[2],
    ]
    # A holds cell 3 from time 2 on: B can never stop there, nor pass it to reach cell 4
    assert search(grid, ahead, cell[0], 0, cell[3], zero, horizon=10, budget=1000) is None
    assert search(grid, ahead, cell[0], 0, cell[4], zero, horizon=10, budget=1000) is None
    # with a horizon of 2 steps B cannot reach cell 2 (it needs 3)
    assert search(grid, ahead, cell[0], 0, cell[2], zero, horizon=2, budget=1000) is None


def test_a_robot_planned_first_does_not_run_over_one_not_planned_yet() -> None:
    # row 0: # # P # #      B (on (1, 1)) goes into the pocket P; A (on (1, 0)) must pass B's cell
    # row 1: A B . . G      to reach G. Planned first, A may not enter B's cell at step 1 (B stands
    pw = 7  # there at the start of that step), so B can still step aside: no restart needed
    open_cells = np.zeros(4 * pw, dtype=bool)
    pocket, a, b, goal = pw + 3, 2 * pw + 1, 2 * pw + 2, 2 * pw + 5
    open_cells[[pocket, a, b, 2 * pw + 3, 2 * pw + 4, goal]] = True
    zero = np.zeros(4 * pw, dtype=np.int32)
    tasks = [Task(0, a, 0, goal, False), Task(1, b, 0, pocket, False)]
    plans, unplanned = plan_all(SpaceTimeMap(open_cells, pw), tasks, [], {goal: zero, pocket: zero}, 20, 1000, 0)
    assert unplanned == []
    (_, pa), (_, pb) = plans[0], plans[1]
    assert pa[-1] == goal and pb[-1] == pocket
    at = lambda path, k: path[min(k, len(path) - 1)]  # noqa: E731  (a robot stays on its last cell)
    for k in range(max(len(pa), len(pb))):
        for mine, other in ((pa, pb), (pb, pa)):
            assert at(mine, k + 1) != at(other, k + 1)  # one robot a cell
            if at(mine, k + 1) != at(mine, k):  # a move: into no cell occupied at the start of the step
                assert at(mine, k + 1) != at(other, k), (pa, pb, k)


def test_diagonal_squeeze_follows_the_corner_cutting_setting() -> None:
    pw = 4  # a 2 x 2 grid: free (0, 0) and (1, 1), walls on the other diagonal
    open_cells = np.zeros(4 * pw, dtype=bool)
    a, b = pw + 1, 2 * pw + 2
    open_cells[[a, b]] = True
    zero = np.zeros(4 * pw, dtype=np.int32)
    assert search(SpaceTimeMap(open_cells, pw, True), Reservations(), a, 0, b, zero, 5, 100) == [a, b]
    assert search(SpaceTimeMap(open_cells, pw, False), Reservations(), a, 0, b, zero, 5, 100) is None


def test_a_goal_someone_passes_later_is_reached_after_they_passed() -> None:
    grid, pw = corridor(5)
    cell = [pw + 1 + c for c in range(5)]
    passing = Reservations()
    passing.add(0, [cell[4], cell[3], cell[2], cell[1], cell[0]], hold=False)  # westward, through cell 2 at time 2
    heuristic = np.abs(np.arange(3 * pw) - cell[2]).astype(np.int32)
    assert passing.free_from(cell[2], 3) and not passing.free_from(cell[2], 2)
    assert not passing.may_stand(cell[3], 0)  # A enters cell 3 at step 1: nobody may be there at time 0
    assert passing.may_enter(cell[3], 2) and not passing.may_enter(cell[3], 1)
    assert search(grid, passing, cell[2], 0, cell[2], heuristic, 10, 100) is None  # A needs cell 2 at time 2
    # B from cell 0 ... A comes west through cell 0 at time 4: B cannot stay, and the corridor has no room
    assert search(grid, passing, cell[0], 0, cell[2], heuristic, 10, 100) is None


@pytest.mark.parametrize("seed", range(40))
def test_plans_are_carried_out_without_a_refused_move_on_random_static_maps(seed: int) -> None:
    rng = np.random.default_rng(seed)
    scenario = dataclasses.replace(random_scenario(rng), moving_obstacles=(), max_steps=80)
    env = ca.parallel_env(scenario, on_arrival="leave", corner_cutting=bool(seed % 2))
    try:
        env.reset(seed=0)
    except ValueError:
        pytest.skip("a nest this map cannot reach without corner cutting")
    record = rollout(env, PlannerPolicy(env), 0)
    metrics = record.metrics
    assert metrics["collisions"] == 0
    assert metrics["makespan"] >= metrics["makespan_lower_bound"] or not metrics["success"]


@pytest.mark.parametrize(
    ("family", "maps"),
    [(f, 1) for f in sorted(FAMILIES)] + [pytest.param(f, 3, marks=pytest.mark.slow) for f in sorted(FAMILIES)],
)
def test_every_robot_home_on_held_out_maps_of_every_family(family: str, maps: int) -> None:
    for seed in FAMILIES[family].heldout_seeds[:maps]:
        env = ca.parallel_env(f"{family}/{seed}", on_arrival="leave")
        metrics = rollout(env, PlannerPolicy(env), 0).metrics
        assert metrics["success"], f"{family}/{seed}"
        if not FAMILIES[family].make(seed).moving_obstacles:
            assert metrics["collisions"] == 0


def test_the_planner_is_registered_deterministic_and_marked_centralised() -> None:
    assert POLICIES["planner"] is PlannerPolicy and "planner" in CENTRALISED
    runs = []
    for _ in range(2):
        env = ca.parallel_env("traps/1000000", on_arrival="leave")
        runs.append(rollout(env, PlannerPolicy(env), 0).as_dict())
    assert runs[0] == runs[1]
    with pytest.raises(TypeError, match="acts on the env's state"):
        PlannerPolicy(ca.parallel_env("paper_rect")).act_batch(np.zeros((1, 1), dtype=np.float32))
    with pytest.raises(ValueError, match="planner budget must be >= 1"):
        PlannerPolicy(ca.parallel_env("paper_rect"), budget=0)


@pytest.mark.parametrize("seed", range(40))
def test_pibt_never_asks_for_a_move_the_env_refuses_on_random_static_maps(seed: int) -> None:
    rng = np.random.default_rng(seed)
    scenario = dataclasses.replace(random_scenario(rng), moving_obstacles=(), max_steps=80)
    env = ca.parallel_env(scenario, on_arrival="leave")
    record = rollout(env, PIBTPolicy(env, seed=seed), 0)
    assert record.metrics["collisions"] == 0


@pytest.mark.parametrize("family", sorted(FAMILIES))
def test_pibt_brings_every_robot_home_on_held_out_maps_of_every_family(family: str) -> None:
    seed = FAMILIES[family].heldout_seeds[0]
    env = ca.parallel_env(f"{family}/{seed}", on_arrival="leave")
    metrics = rollout(env, PIBTPolicy(env, seed=0), 0).metrics
    assert metrics["success"], f"{family}/{seed}"


def test_pibt_asks_a_neighbour_to_step_aside_and_backtracks_when_it_cannot() -> None:
    from cellular_ants_env.planners.board import Board
    from cellular_ants_env.planners.pibt import Decision

    env = ca.parallel_env(ca.Scenario.from_ascii("SS..NN\n.#####", n_groups=1, max_steps=20))
    board = Board.of(env)

    def cell(r: int, c: int) -> int:
        return (r + 1) * board.padded_width + c + 1

    rng = np.random.default_rng(0)
    # robot 0 on (0, 0) wants (0, 1), robot 1's cell: robot 1 steps aside east (toward its
    # nest) and robot 0 stays, to enter next step (it may not follow into a cell left now)
    cells, nests = [cell(0, 0), cell(0, 1)], [cell(0, 4), cell(0, 5)]
    d = Decision(board, board.static_open, cells, nests, {cells[0]: 0, cells[1]: 1}, set())
    assert d.choose(0, rng, must_move=False)
    assert d.next_cell == {1: cell(0, 2), 0: cell(0, 0)}
    # robot 1 boxed in (a robot at home on (0, 2), robot 0 west of it, walls and (1, 0)
    # taken by robot 3): it cannot step aside, so robot 0 takes its next cell (its own)
    cells3 = [cell(0, 0), cell(0, 1), cell(0, 2), cell(1, 0)]
    nests3 = [cell(0, 4), cell(0, 5), cell(0, 2), cell(0, 3)]
    occupant = {c: i for i, c in enumerate(cells3)}
    d = Decision(board, board.static_open, cells3, nests3, occupant, {2})
    d.claimed.add(cell(1, 0))
    d.next_cell[3] = cell(1, 0)
    assert d.choose(0, rng, must_move=False)
    assert d.next_cell[0] == cell(0, 0) and 1 not in d.next_cell


def test_pibt_is_registered_and_deterministic_per_seed() -> None:
    assert POLICIES["pibt"] is PIBTPolicy and "pibt" not in CENTRALISED
    runs = []
    for _ in range(2):
        env = ca.parallel_env("corridors/1000000", on_arrival="leave")
        runs.append(rollout(env, PIBTPolicy(env, seed=3), 0).as_dict())
    assert runs[0] == runs[1]
