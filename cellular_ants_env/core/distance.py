"""Geodesic distances on the grid: 8-connected breadth-first search over free cells.

A move goes to any of the 8 Moore neighbours (diagonals cost one step, like straight moves).
With ``corner_cutting=True`` (the env's default) a diagonal move may pass between two
diagonally touching obstacle cells: only the target cell matters. With ``corner_cutting=False``
(as a body moves) a diagonal move is closed when both cells beside it (the two orthogonal
neighbours it passes between) are obstacles or the grid's edge.
"""

from __future__ import annotations

from collections import deque
from typing import Final

import numpy as np
import numpy.typing as npt

from cellular_ants_env.types import MOVES

#: Distance given to cells that cannot be reached.
UNREACHABLE: Final[int] = np.iinfo(np.int32).max


def distance_fields(
    free: npt.NDArray[np.bool_], sources: npt.NDArray[np.int64], corner_cutting: bool = True
) -> npt.NDArray[np.int32]:
    """Steps from each source cell to every cell: one breadth-first search over every source's
    grid at once that expands only the frontier (so a field costs time in proportion to the
    cells it reaches, not to cells x distance).

    Args:
        free: ``(H, W)`` cells a robot may stand on.
        sources: ``(K, 2)`` ``(row, col)`` source cells (they count as free).
        corner_cutting: whether a diagonal move may pass between two blocked cells.

    Returns:
        ``(K, H, W)`` int32 step counts, ``UNREACHABLE`` where no path exists.
    """
    height, width = free.shape
    pw = width + 2
    open_cells = np.zeros((height + 2, pw), dtype=bool)  # padded by one blocked cell
    open_cells[1:-1, 1:-1] = free
    open_flat = open_cells.reshape(-1)
    steps = [(int(dr), int(dc)) for dr, dc in MOVES[1:]]
    offsets = np.array([dr * pw + dc for dr, dc in steps], dtype=np.int64)
    # a diagonal step from X passes X + (dr, 0) and X + (0, dc): without corner cutting one must be free
    diagonals = [(j, dr * pw, dc) for j, (dr, dc) in enumerate(steps) if dr and dc and not corner_cutting]
    # every source's grid in one flat array: cell c of source k at k * size + c (the blocked
    # padding keeps each step inside its own grid)
    size = open_flat.size
    starts = np.asarray(sources, dtype=np.int64).reshape(-1, 2)
    dist = np.full(len(starts) * size, UNREACHABLE, dtype=np.int32)
    frontier = np.arange(len(starts), dtype=np.int64) * size + (starts[:, 0] + 1) * pw + starts[:, 1] + 1
    dist[frontier] = 0
    passable = np.tile(open_flat, len(starts))  # each source's open cells
    unseen = passable.copy()  # open and not reached yet
    unseen[frontier] = False
    step = 0
    while len(frontier):
        step += 1
        cand = frontier[:, None] + offsets[None, :]  # (F, 8) neighbours of the frontier
        ok = unseen[cand]
        for j, row_step, col_step in diagonals:
            ok[:, j] &= passable[frontier + row_step] | passable[frontier + col_step]
        frontier = np.unique(cand[ok])
        unseen[frontier] = False
        dist[frontier] = step
    return dist.reshape(len(starts), height + 2, pw)[:, 1:-1, 1:-1].copy()


def _squeezes(free: npt.NDArray[np.bool_], r: int, c: int, dr: int, dc: int) -> bool:
    """The move from ``(r, c)`` by ``(dr, dc)`` passes between two blocked cells (off-grid is blocked)."""
    if not (dr and dc):
        return False
    height, width = free.shape

    def blocked(rr: int, cc: int) -> bool:
        return not (0 <= rr < height and 0 <= cc < width and free[rr, cc])

    return blocked(r + dr, c) and blocked(r, c + dc)


def distance_field_reference(
    free: npt.NDArray[np.bool_], source: tuple[int, int], corner_cutting: bool = True
) -> npt.NDArray[np.int32]:
    """Loop reference of :func:`distance_fields` for one source (plain BFS with a queue)."""
    height, width = free.shape
    dist = np.full((height, width), UNREACHABLE, dtype=np.int32)
    dist[source] = 0
    queue = deque([source])
    while queue:
        r, c = queue.popleft()
        for dr, dc in MOVES[1:]:
            nr, nc = r + int(dr), c + int(dc)
            if 0 <= nr < height and 0 <= nc < width and free[nr, nc] and dist[nr, nc] == UNREACHABLE:
                if not corner_cutting and _squeezes(free, r, c, int(dr), int(dc)):
                    continue
                dist[nr, nc] = dist[r, c] + 1
                queue.append((nr, nc))
    return dist


#: Largest ``robots x cells`` for which per-nest geodesic fields are kept (int32: 16 MiB).
GEODESIC_CELL_BUDGET: Final[int] = 2**22


def component_labels(free: npt.NDArray[np.bool_], corner_cutting: bool = True) -> npt.NDArray[np.int64]:
    """Label the regions of ``free`` cells a robot can walk between: ``(H, W)``, -1 on blocked
    cells, 0, 1, ... in the order of each region's first cell (row by row).

    With corner cutting the regions are the 8-connected ones. Without it a diagonal move is
    open only when a cell beside it is free, and then that cell joins the two orthogonally:
    the regions are the 4-connected ones. scipy's ``ndimage.label`` labels them (in C: a
    2,048-side map in well under a second)."""
    from scipy import ndimage

    structure = np.ones((3, 3), dtype=bool) if corner_cutting else ndimage.generate_binary_structure(2, 1)
    labels, _ = ndimage.label(np.asarray(free, dtype=bool), structure=structure)
    return labels.astype(np.int64) - 1
