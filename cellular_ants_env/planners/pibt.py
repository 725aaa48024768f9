"""``pibt``: Priority Inheritance with Backtracking, one step at a time, on the env's move model.

The decentralised peer of the CA rules among planners: every robot decides its next cell each
step from what is local to it (its Moore neighbourhood: walls, movers, robots; its nest's
distance field, i.e. the static map known beforehand) and from one exchange with the robots
beside it (2-hop communication: a robot may ask a neighbour to step aside, and the neighbour
answers from its own Moore neighbourhood). Decisions are taken in priority order: a robot's
priority grows by one every step it is not home (with a fixed random tie-break per episode), so
a robot that has waited long goes first, the rule that makes PIBT reach every goal on graphs
where robots may follow each other.

The env's move model differs from PIBT's usual one: a robot may not enter a cell another robot
leaves in the same step. So a robot whose best cell holds a robot that has not decided yet
asks that robot to move to one of its free cells (the neighbour inherits the asker's priority
for that choice) and stays this step, to enter next step; a neighbour that cannot move
(backtracking) makes the asker try its next cell. Robots home never move (they hold their
nests), and robots waiting for release are not on the grid.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from cellular_ants_env.planners.board import Board
from cellular_ants_env.planners.spacetime import SpaceTimeMap
from cellular_ants_env.policies.base import BasePolicy, ObsArray
from cellular_ants_env.types import ACTIVE, ARRIVED


class PIBTPolicy(BasePolicy):
    """PIBT over the env's move model (see the module docstring).

    Args:
        env: the env it acts in; it reads ``env.scenario``, ``env.simulation.facts(0)`` and
            the world's moving-obstacle cells every step.
        seed: seeds the tie-break of priorities and of equally good cells.
    """

    name = "pibt"
    #: decisions are local (a robot, its Moore neighbourhood and its neighbours' answers)
    centralised = False

    def __init__(self, env: Any, seed: int | None = None) -> None:
        super().__init__(env, seed)
        self.env = env
        self._board: Board | None = None
        self._priority = np.zeros(0)

    def reset(self) -> None:
        super().reset()
        self._board = None

    def act_batch(self, obs: ObsArray) -> np.ndarray:
        raise TypeError("pibt acts on the env's state: call act(observations) with agent names")

    def act(self, observations: dict[str, ObsArray]) -> dict[str, int]:
        if self._board is None:
            self._board = Board.of(self.env)
            n = len(self._board.index)
            self._priority = self.rng.random(n)  # tie-breaks in [0, 1)
        board = self._board
        facts = self.env.simulation.facts(0)
        cells, nests, status = facts.cell.tolist(), facts.nest.tolist(), facts.status.tolist()
        open_now = board.open_now(board.mover_cells(self.env))
        on_grid = [i for i, s in enumerate(status) if s == ACTIVE]
        for i in on_grid:
            self._priority[i] += 1.0
        occupant = {cells[i]: i for i, s in enumerate(status) if s in (ACTIVE, ARRIVED)}
        home = {i for i, s in enumerate(status) if s == ARRIVED}
        decision = Decision(board, open_now, cells, nests, occupant, home)
        for i in sorted(on_grid, key=lambda r: -self._priority[r]):
            if i not in decision.next_cell:
                decision.choose(i, self.rng, must_move=False)
        actions = {}
        for agent in observations:
            i = board.index[agent]
            nxt = decision.next_cell.get(i, cells[i])
            actions[agent] = board.offsets.get(nxt - cells[i], 0)
        return actions


class Decision:
    """One step's choices, robot by robot (the claims of the robots that chose before)."""

    def __init__(
        self,
        board: Board,
        open_now: np.ndarray,
        cells: list[int],
        nests: list[int],
        occupant: dict[int, int],
        home: set[int],
    ) -> None:
        self.board, self.cells, self.nests = board, cells, nests
        self.occupant, self.home = occupant, home
        self.next_cell: dict[int, int] = {}
        self.claimed: set[int] = set()
        self._grid = SpaceTimeMap(open_now, board.padded_width, board.corner_cutting)

    def candidates(self, i: int, rng: np.random.Generator) -> list[int]:
        """Robot ``i``'s cells for next step (its own included), best first: fewer steps to
        its nest, then a random tie-break."""
        out = [nxt for _, nxt in self._grid.moves(self.cells[i])]
        field = self.board.distances[self.nests[i]]
        ties = rng.random(len(out))
        order = sorted(range(len(out)), key=lambda k: (int(field[out[k]]), ties[k]))
        return [out[k] for k in order]

    def choose(self, i: int, rng: np.random.Generator, must_move: bool) -> bool:
        """Decide robot ``i``'s next cell; ``must_move``: it was asked to step aside (its own
        cell is no answer, and it may not ask further). False: no cell found."""
        cell = self.cells[i]
        for nxt in self.candidates(i, rng):
            if nxt in self.claimed:
                continue
            if nxt == cell:
                if must_move:
                    continue
                return self._take(i, cell)
            other = self.occupant.get(nxt)
            if other is None:
                return self._take(i, nxt)
            if must_move or other in self.next_cell or other in self.home:
                continue  # occupied for this step: decided, home, or nobody left to ask
            if self.choose(other, rng, must_move=True):
                return self._take(i, cell)  # it steps aside; i enters next step
        if must_move:
            return False
        return self._take(i, cell)

    def _take(self, i: int, cell: int) -> bool:
        self.next_cell[i] = cell
        self.claimed.add(cell)
        return True
