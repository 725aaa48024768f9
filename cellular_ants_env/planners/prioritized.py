"""``planner``: a centralised planner, prioritized planning by space-time A* (the yardstick).

It is *centralised*: it reads the whole map and every robot from the env (``env.scenario``
and the backend's :class:`~cellular_ants_env.backends.RobotFacts`), not the robots'
observations, so it is not a peer of the CA rules or of a learned policy; it shows how far
"every robot home" is from good. Every table marks it so.

At each step it checks the plan against the world: a robot not where its plan says, a nest
changed by a slot swap, a robot released at another time than planned, a moving obstacle that
moved, or robots without a plan. Then it plans again from the current state, robot by robot in
priority order (:func:`plan_all`): the robots already home hold their cells, then each robot
searches the fastest path to its nest through the (cell, time) pairs the robots before it
left (:mod:`~cellular_ants_env.planners.spacetime`, the env's own move model). A robot that
finds no path moves to the front of the order and the planning starts again, a few times;
robots still without a path stay where they are this step and the planner tries again next
step. Moving obstacles are taken as standing where they are until they move.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
import numpy.typing as npt

from cellular_ants_env.errors import check_int
from cellular_ants_env.planners.board import Board
from cellular_ants_env.planners.spacetime import Reservations, SpaceTimeMap, search
from cellular_ants_env.policies.base import BasePolicy, ObsArray
from cellular_ants_env.types import ARRIVED, WAITING


@dataclass(frozen=True)
class Task:
    """One robot to plan for: where it is (or enters), from when, and where it goes."""

    robot: int
    cell: int  # its cell now, or the start cell it will be released on
    earliest: int  # 0 on the grid; for a waiting robot the first time it may be released (>= 1)
    goal: int
    waiting: bool


def release_time(reservations: Reservations, cell: int, earliest: int, horizon: int) -> int:
    """When the env releases a robot due at time ``earliest`` onto ``cell``: the first time
    from then at which no planned robot stands on it (the env does not wait for a plan)."""
    k = earliest
    while k < horizon and not reservations.may_enter(cell, k):
        k += 1
    return k


def plan_all(
    grid: SpaceTimeMap,
    tasks: list[Task],
    home: list[int],
    heuristics: dict[int, npt.NDArray[np.int32]],
    horizon: int,
    budget: int,
    restarts: int,
) -> tuple[dict[int, tuple[int, list[int]]], list[int]]:
    """Prioritized planning: ``(plans, unplanned)``, ``plans[robot] = (start time, path)``.

    ``home``: cells of the robots already home (held for good). Tasks are tried in the given
    order; one that fails moves to the front and the planning starts again (``restarts`` times).
    Every robot on the grid stands on its cell now, planned or not: nobody planned before it may
    enter that cell at the first step (the env refuses a move into a cell occupied at the start
    of the step), so a robot planned later can still step aside.
    """
    order = list(tasks)
    best: tuple[dict[int, tuple[int, list[int]]], list[int]] = ({}, [t.robot for t in tasks])
    for _ in range(restarts + 1):
        reservations = Reservations()
        for cell in home:
            reservations.add(0, [cell], hold=True)
        standing = {(t.cell, 0) for t in order if not t.waiting}
        reservations.occupied |= standing  # each robot's own cell is freed for its own search
        plans: dict[int, tuple[int, list[int]]] = {}
        failed: list[Task] = []
        for task in order:
            start = release_time(reservations, task.cell, task.earliest, horizon) if task.waiting else 0
            if not task.waiting:
                reservations.occupied.discard((task.cell, 0))
            path = search(grid, reservations, task.cell, start, task.goal, heuristics[task.goal], horizon, budget)
            if path is None:
                failed.append(task)
                if not task.waiting:
                    reservations.occupied.add((task.cell, 0))  # it stays there this step
                continue
            reservations.add(start, path, hold=True)
            plans[task.robot] = (start, path)
        if len(failed) < len(best[1]):
            best = (plans, [t.robot for t in failed])
        if not failed:
            break
        order = failed + [t for t in order if t not in failed]
    return best


def hold_back(plans: dict[int, tuple[int, list[int]]], staying: dict[int, int]) -> dict[int, int]:
    """The robots that stay where they are this step: ``staying`` (robot -> cell) and, until
    none is left, every planned robot whose first move enters the cell of one that stays (the
    env would refuse it: the cell is not free at the start of the step)."""
    staying = dict(staying)
    while True:
        cells = set(staying.values())
        blocked = [
            robot
            for robot, (start, path) in plans.items()
            if robot not in staying and start == 0 and len(path) > 1 and path[1] in cells
        ]
        if not blocked:
            return staying
        for robot in blocked:
            staying[robot] = plans[robot][1][0]


class PlannerPolicy(BasePolicy):
    """Centralised prioritized planning over the env's move model (see the module docstring).

    Args:
        env: the env it acts in; it reads ``env.scenario``, ``env.simulation.facts(0)`` and the
            world's cell codes (moving obstacles) at every step.
        seed: unused (the planner is deterministic); kept for the policy factory's signature.
        budget: states a search may expand before it gives up on a robot (this step).
        restarts: times the planning starts again with the failed robots first.
    """

    name = "planner"
    #: it reads the whole state of the env, not the robots' observations
    centralised = True

    def __init__(self, env: Any, seed: int | None = None, budget: int = 20_000, restarts: int = 3) -> None:
        super().__init__(env, seed)
        self.env = env
        self.budget = check_int("planner budget", budget, minimum=1)
        self.restarts = check_int("planner restarts", restarts, minimum=0)
        self.replans = 0
        self._reset_state()

    def _reset_state(self) -> None:
        self._t = 0
        self._plans: dict[int, tuple[int, list[int]]] = {}
        self._planned_at = 0
        self._planned_nests: npt.NDArray[np.int64] | None = None
        self._movers: npt.NDArray[np.int64] | None = None
        self._incomplete = True
        self._board: Board | None = None

    def reset(self) -> None:
        super().reset()
        self._reset_state()
        self.replans = 0

    # ------------------------------------------------------------------ acting
    def act(self, observations: dict[str, ObsArray]) -> dict[str, int]:
        if self._board is None:
            self._board = Board.of(self.env)
        board = self._board
        facts = self.env.simulation.facts(0)
        movers = board.mover_cells(self.env)
        if self._needs_plan(facts, movers):
            self._plan(facts, movers)
        k = self._t - self._planned_at
        actions = {}
        for agent in observations:
            robot = board.index[agent]
            actions[agent] = self._action(robot, int(facts.cell[robot]), k)
        self._t += 1
        return actions

    def act_batch(self, obs: ObsArray) -> npt.NDArray[np.int64]:
        raise TypeError("the planner acts on the env's state: call act(observations) with agent names")

    def _action(self, robot: int, cell: int, k: int) -> int:
        plan = self._plans.get(robot)
        if plan is None:
            return 0
        start, path = plan
        j = k - start
        if j < 0 or j + 1 >= len(path):
            return 0
        assert self._board is not None
        return self._board.offsets.get(path[j + 1] - cell, 0)

    def _where_planned(self, robot: int, k: int) -> int | None:
        """The cell the plan puts ``robot`` on at time ``k`` (None: not yet on the grid)."""
        start, path = self._plans[robot]
        if k < start:
            return None
        return path[min(k - start, len(path) - 1)]

    def _needs_plan(self, facts: Any, movers: npt.NDArray[np.int64]) -> bool:
        if self._incomplete or self._planned_nests is None:
            return True
        if not np.array_equal(self._planned_nests, facts.nest):
            return True  # a slot swap changed nests
        if self._movers is None or not np.array_equal(self._movers, movers):
            return True
        k = self._t - self._planned_at
        for robot in range(len(facts.cell)):
            status = int(facts.status[robot])
            if status == ARRIVED:
                continue
            planned = self._where_planned(robot, k)
            if (status == WAITING) != (planned is None) or (planned is not None and planned != int(facts.cell[robot])):
                return True
        return False

    def _plan(self, facts: Any, movers: npt.NDArray[np.int64]) -> None:
        board = self._board
        assert board is not None
        self.replans += 1
        grid = SpaceTimeMap(board.open_now(movers), board.padded_width, board.corner_cutting)
        horizon = int(self.env.simulation.max_cycles[0]) - self._t
        home, tasks = [], []
        for robot in range(len(facts.cell)):
            status, cell, nest = int(facts.status[robot]), int(facts.cell[robot]), int(facts.nest[robot])
            if status == ARRIVED:
                home.append(cell)
            elif status == WAITING:
                earliest = max(int(board.release_steps[robot]) - self._t, 1)
                tasks.append(Task(robot, cell, earliest, nest, True))
            else:
                tasks.append(Task(robot, cell, 0, nest, False))
        on_grid = [t for t in tasks if not t.waiting]
        on_grid.sort(key=lambda t: (-int(board.distances[t.goal][t.cell]), t.robot))
        waiting = sorted((t for t in tasks if t.waiting), key=lambda t: (t.earliest, t.robot))
        plans, unplanned = plan_all(
            grid, on_grid + waiting, home, board.distances, max(horizon, 1), self.budget, self.restarts
        )
        cells = {t.robot: t.cell for t in tasks if not t.waiting}
        stay = hold_back(plans, {robot: cells[robot] for robot in unplanned if robot in cells})
        for robot, cell in stay.items():  # they stay this step and the planner tries again next step
            plans[robot] = (0, [cell])
        for robot in unplanned:  # a waiting one enters when the env releases it
            if robot not in cells:
                task = next(t for t in tasks if t.robot == robot)
                plans[robot] = (task.earliest, [task.cell])
        self._plans = plans
        self._planned_at = self._t
        self._planned_nests = facts.nest.copy()
        self._movers = movers
        self._incomplete = bool(unplanned)
