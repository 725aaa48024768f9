"""Space-time search over the env's own move model (pure logic: no env, no I/O).

Cells are flat indices into the grid padded by its one-cell frame (``(row + 1) * (width + 2) +
col + 1``), as in the backends' :class:`~cellular_ants_env.backends.RobotFacts`. Time ``k`` is
steps from now: ``path[k]`` is where a robot stands after ``k`` more steps.

The move model is the env's (``World.resolve_moves``, all from the state at the start of a step):

* a robot may enter a cell only if no robot stands on it at the start of the step (it may not
  follow a robot into the cell that robot leaves in the same step) and no other robot enters it;
* static obstacles and the cells of moving obstacles are closed; without corner cutting a
  diagonal move between two closed cells (walls or movers) that touch at a corner is refused;
* a robot that reaches its nest arrives and stays there for good (an occupied cell).

So a plan ``p`` of one robot forbids another robot ``x`` to stand on ``p[k]`` at time ``k``,
and also on ``p[k + 1]`` at time ``k`` when ``p`` enters that cell at step ``k + 1`` (``x``
would block the move). :class:`Reservations` holds those forbidden (cell, time) pairs.
"""

from __future__ import annotations

import heapq
from dataclasses import dataclass, field

import numpy as np
import numpy.typing as npt

from cellular_ants_env.types import MOVES

#: Time beyond every plan: a robot's last cell is held from its last step on.
FOREVER = 1 << 40


@dataclass(frozen=True)
class SpaceTimeMap:
    """The grid a search runs on.

    Attributes:
        open_cells: ``(Hp * Wp,)`` cells a robot may stand on (no wall, no frame, no mover).
        padded_width: ``W + 2``.
        corner_cutting: whether a diagonal move may pass between two closed cells.
    """

    open_cells: npt.NDArray[np.bool_]
    padded_width: int
    corner_cutting: bool = True

    def moves(self, cell: int) -> list[tuple[int, int]]:
        """``(action, next cell)`` of every move from ``cell`` into an open cell (stay included)."""
        out = []
        pw, open_ = self.padded_width, self.open_cells
        for action, (dr, dc) in enumerate(MOVES.tolist()):
            nxt = cell + dr * pw + dc
            if not open_[nxt]:
                continue
            if dr and dc and not self.corner_cutting and not open_[cell + dr * pw] and not open_[cell + dc]:
                continue  # squeezed between two closed cells touching at a corner
            out.append((action, nxt))
        return out


@dataclass
class Reservations:
    """The (cell, time) pairs planned robots forbid to the robots planned after them."""

    #: cells occupied at time k (a robot stands there)
    occupied: set[tuple[int, int]] = field(default_factory=set)
    #: cells a robot enters at step k + 1: nobody else may stand there at time k
    entered: set[tuple[int, int]] = field(default_factory=set)
    #: cell -> time from which a robot stays on it for good
    held: dict[int, int] = field(default_factory=dict)
    #: cell -> the last time it is occupied or entered (for the test that a goal stays free)
    last: dict[int, int] = field(default_factory=dict)

    def add(self, start: int, path: list[int], hold: bool) -> None:
        """Reserve ``path`` (``path[j]`` at time ``start + j``); ``hold``: its last cell for good."""
        for j, cell in enumerate(path):
            k = start + j
            self.occupied.add((cell, k))
            if j and path[j - 1] != cell:
                self.entered.add((cell, k - 1))
            self.last[cell] = max(self.last.get(cell, -1), k)
        if hold and path:
            end = start + len(path) - 1
            self.held[path[-1]] = min(self.held.get(path[-1], FOREVER), end)

    def may_stand(self, cell: int, k: int) -> bool:
        """Whether a robot may be on ``cell`` at time ``k``."""
        if (cell, k) in self.occupied or (cell, k) in self.entered:
            return False
        return self.held.get(cell, FOREVER) > k

    def may_enter(self, cell: int, k: int) -> bool:
        """Whether a robot may move into ``cell`` at step ``k + 1`` (nobody there at time ``k``)."""
        return (cell, k) not in self.occupied and self.held.get(cell, FOREVER) > k

    def free_from(self, cell: int, k: int) -> bool:
        """Whether nobody needs ``cell`` at time ``k`` or later (a robot may stop there for good)."""
        return self.last.get(cell, -1) < k and self.held.get(cell, FOREVER) > k


def search(
    grid: SpaceTimeMap,
    reservations: Reservations,
    start: int,
    start_time: int,
    goal: int,
    heuristic: npt.NDArray[np.int32],
    horizon: int,
    budget: int,
) -> list[int] | None:
    """The fastest path from ``start`` at time ``start_time`` to ``goal``, where the robot then
    stays for good, avoiding ``reservations``; ``path[j]`` is its cell at ``start_time + j``.

    A* over (cell, time) with ``heuristic`` (steps to ``goal`` on the static map, an admissible
    bound); the robot may not pass over ``goal`` before it stops there (it would arrive). None
    when no such path ends by time ``horizon`` or ``budget`` states were expanded.
    """
    if not reservations.may_stand(start, start_time):
        return None
    if start == goal:
        return [start] if reservations.free_from(goal, start_time) else None
    moves: dict[int, list[tuple[int, int]]] = {}
    came: dict[tuple[int, int], tuple[int, int]] = {}
    frontier = [(start_time + int(heuristic[start]), -start_time, start)]
    seen = {(start, start_time)}
    expanded = 0
    while frontier:
        _, neg_k, cell = heapq.heappop(frontier)
        k = -neg_k
        if cell == goal:
            return _unwind(came, (cell, k), (start, start_time))
        expanded += 1
        if expanded > budget or k >= horizon:
            if expanded > budget:
                return None
            continue
        if cell not in moves:
            moves[cell] = grid.moves(cell)
        for _, nxt in moves[cell]:
            state = (nxt, k + 1)
            if state in seen or int(heuristic[nxt]) + k + 1 > horizon:
                continue
            if nxt != cell and not reservations.may_enter(nxt, k):
                continue
            if not reservations.may_stand(nxt, k + 1):
                continue
            if nxt == goal and not reservations.free_from(goal, k + 1):
                continue  # it would arrive on a cell someone still needs
            seen.add(state)
            came[state] = (cell, k)
            heapq.heappush(frontier, (k + 1 + int(heuristic[nxt]), -(k + 1), nxt))
    return None


def _unwind(came: dict[tuple[int, int], tuple[int, int]], end: tuple[int, int], start: tuple[int, int]) -> list[int]:
    path = [end[0]]
    state = end
    while state != start:
        state = came[state]
        path.append(state[0])
    path.reverse()
    return path
