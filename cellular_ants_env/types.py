"""Shared vocabulary: the action table, cell-state codes and array aliases.

Everything here is plain data (stdlib and numpy). The env, the CA-rule policy and the
renderer all read the same ``MOVES`` table, so an action index means the same move
everywhere.

Coordinates are ``(row, col)`` with row 0 at the top of the map; "north" is row - 1 and
"east" is col + 1. "Left" and "right" in the formation are west and east in map terms.
"""

from __future__ import annotations

from typing import Final

import numpy as np
import numpy.typing as npt

#: Names of the nine actions, in action-index order.
ACTION_NAMES: Final[tuple[str, ...]] = ("stay", "N", "NE", "E", "SE", "S", "SW", "W", "NW")

#: ``MOVES[a] = (d_row, d_col)`` of action ``a``. Read-only.
MOVES: Final[npt.NDArray[np.int64]] = np.array(
    [(0, 0), (-1, 0), (-1, 1), (0, 1), (1, 1), (1, 0), (1, -1), (0, -1), (-1, -1)],
    dtype=np.int64,
)
MOVES.setflags(write=False)

N_ACTIONS: Final[int] = len(ACTION_NAMES)
STAY: Final[int] = 0

#: Euclidean length of each move, in cells (0, 1 or sqrt(2)).
MOVE_LENGTHS: Final[npt.NDArray[np.float64]] = np.hypot(MOVES[:, 0], MOVES[:, 1])
MOVE_LENGTHS.setflags(write=False)

#: The Moore patch in observation order: row-major over the 3x3 block, so index 4 is the
#: robot's own cell. ``MOORE[k] = (d_row, d_col)``.
MOORE: Final[npt.NDArray[np.int64]] = np.array([(dr, dc) for dr in (-1, 0, 1) for dc in (-1, 0, 1)], dtype=np.int64)
MOORE.setflags(write=False)

#: ``MOORE_OF_ACTION[a]`` is the index in the Moore patch of the cell action ``a`` moves to.
MOORE_OF_ACTION: Final[npt.NDArray[np.int64]] = np.array(
    [int((MOVES[a, 0] + 1) * 3 + (MOVES[a, 1] + 1)) for a in range(N_ACTIONS)], dtype=np.int64
)
MOORE_OF_ACTION.setflags(write=False)

#: ``ACTION_OF_STEP[(d_row + 1) * 3 + (d_col + 1)]`` is the action moving by ``(d_row, d_col)``.
ACTION_OF_STEP: Final[npt.NDArray[np.int64]] = np.zeros(9, dtype=np.int64)
ACTION_OF_STEP[(MOVES[:, 0] + 1) * 3 + (MOVES[:, 1] + 1)] = np.arange(N_ACTIONS)
ACTION_OF_STEP.setflags(write=False)

#: Robot status codes.
WAITING: Final[int] = 0
ACTIVE: Final[int] = 1
ARRIVED: Final[int] = 2


def paper_cell_codes(n_robots: int, levels: int) -> dict[str, int]:
    """Return the paper's cell-state codes (Eqs. 9.1-9.3) extended with a nest code.

    Free is 0, robot ``i`` is ``1 + i``, pheromone level ``k`` (1..L) is ``r + k``,
    obstacle is ``r + L + 1`` and a nest cell that holds nothing else is ``r + L + 2``.
    """
    return {
        "free": 0,
        "robot_first": 1,
        "pheromone_first": n_robots + 1,
        "obstacle": n_robots + levels + 1,
        "nest": n_robots + levels + 2,
    }
