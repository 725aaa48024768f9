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


def diagonal_open(free: npt.NDArray[np.bool_], d_row: int, d_col: int) -> npt.NDArray[np.bool_]:
    """``(H, W)``: a diagonal move between cell X and ``X + (d_row, d_col)`` does not squeeze
    between two blocked cells, i.e. ``X + (d_row, 0)`` or ``X + (0, d_col)`` is free (off the grid
    counts as blocked)."""
    height, width = free.shape
    padded = np.zeros((height + 2, width + 2), dtype=bool)
    padded[1:-1, 1:-1] = free
    beside_row = padded[1 + d_row : 1 + d_row + height, 1 : 1 + width]
    beside_col = padded[1 : 1 + height, 1 + d_col : 1 + d_col + width]
    return beside_row | beside_col


def distance_fields(
    free: npt.NDArray[np.bool_], sources: npt.NDArray[np.int64], corner_cutting: bool = True
) -> npt.NDArray[np.int32]:
    """Steps from each source cell to every cell, vectorised over sources.

    Args:
        free: ``(H, W)`` cells a robot may stand on.
        sources: ``(K, 2)`` ``(row, col)`` source cells (they count as free).
        corner_cutting: whether a diagonal move may pass between two blocked cells.

    Returns:
        ``(K, H, W)`` int32 step counts, ``UNREACHABLE`` where no path exists.
    """
    height, width = free.shape
    n_sources = len(sources)
    dist = np.full((n_sources, height, width), UNREACHABLE, dtype=np.int32)
    reached = np.zeros((n_sources, height + 2, width + 2), dtype=bool)  # padded by one cell
    reached[np.arange(n_sources), sources[:, 0] + 1, sources[:, 1] + 1] = True
    dist[reached[:, 1:-1, 1:-1]] = 0
    passable = free[None, :, :]
    steps = [(int(dr), int(dc)) for dr, dc in MOVES[1:]]
    # cell X is reached from X + (dr, dc); a diagonal step passes X + (dr, 0) and X + (0, dc)
    squeeze = {(dr, dc): diagonal_open(free, dr, dc) for dr, dc in steps if dr and dc and not corner_cutting}
    step = 0
    while True:
        step += 1
        grown = np.zeros((n_sources, height, width), dtype=bool)
        for dr, dc in steps:
            came = reached[:, 1 + dr : 1 + dr + height, 1 + dc : 1 + dc + width]
            grown |= came & squeeze[(dr, dc)] if (dr, dc) in squeeze else came
        frontier = grown & passable & ~reached[:, 1:-1, 1:-1]  # (K, H, W)
        if not frontier.any():
            return dist
        dist[frontier] = step
        reached[:, 1:-1, 1:-1] |= frontier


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
