"""Shared vocabulary: the direction tables, cell-state codes and array aliases.

Everything here is plain data (stdlib and numpy). The env, the CA-rule policy, the sensors
and the renderer all read these tables, so a direction means the same everywhere.

**Directions** have one index: the action index ``a`` (0 the robot's own cell / stay, then
N, NE, E, SE, S, SW, W, NW, clockwise from north), with ``MOVES[a] = (d_row, d_col)``. The CA
rules' *ring* is the same order without the own cell (ring ``k`` = action ``k + 1``, so a turn
of 45 degrees is ``k ± 1 mod 8``). **Cells** of a Moore patch are laid out row-major in the
observation (``MOORE``, own cell at 4); ``MOORE_OF_ACTION`` and ``ACTION_OF_MOORE`` convert,
and ``moore_index`` gives the patch index of an offset.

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
MOORE_OF_ACTION: Final[npt.NDArray[np.int64]] = (MOVES[:, 0] + 1) * 3 + (MOVES[:, 1] + 1)
MOORE_OF_ACTION.setflags(write=False)


def moore_index(offset: npt.NDArray[np.int64]) -> npt.NDArray[np.int64]:
    """Moore-patch index ``(d_row + 1) * 3 + (d_col + 1)`` of ``(..., 2)`` offsets in -1..1."""
    return (offset[..., 0] + 1) * 3 + (offset[..., 1] + 1)


#: ``ACTION_OF_MOORE[m]`` is the action moving to Moore cell ``m`` (0 for the own cell), so
#: ``ACTION_OF_MOORE[moore_index(step)]`` is the action moving by ``step``.
ACTION_OF_MOORE: Final[npt.NDArray[np.int64]] = np.zeros(9, dtype=np.int64)
ACTION_OF_MOORE[moore_index(MOVES)] = np.arange(N_ACTIONS)
ACTION_OF_MOORE.setflags(write=False)
#: ``RING_OF_MOORE[m]`` is the ring index of Moore cell ``m`` (-1 for the own cell).
RING_OF_MOORE: Final[npt.NDArray[np.int64]] = ACTION_OF_MOORE - 1
RING_OF_MOORE.setflags(write=False)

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
