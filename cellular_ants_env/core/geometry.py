"""Obstacle shapes, their rasterisation onto cells, and moving-obstacle tracks (numpy only).

A cell ``(r, c)`` belongs to a shape when the cell's centre ``(r, c)`` lies inside it: a
``Rect`` covers rows ``row .. row + height - 1`` and columns ``col .. col + width - 1``; an
``Ellipse`` covers the cells with ``((r - r0) / a) ** 2 + ((c - c0) / b) ** 2 <= 1``.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

import numpy as np
import numpy.typing as npt

from cellular_ants_env.errors import check_choice, check_int, check_positive_float

Cell = tuple[int, int]


@dataclass(frozen=True)
class Rect:
    """Axis-aligned rectangle of cells with top-left cell ``(row, col)``."""

    row: int
    col: int
    height: int
    width: int

    def __post_init__(self) -> None:
        check_int("Rect.row", self.row)
        check_int("Rect.col", self.col)
        check_int("Rect.height", self.height, minimum=1)
        check_int("Rect.width", self.width, minimum=1)

    def mask(self, height: int, width: int) -> npt.NDArray[np.bool_]:
        """Cells of the rectangle on a ``height x width`` grid (parts outside are cut)."""
        out = np.zeros((height, width), dtype=bool)
        r0, c0 = max(self.row, 0), max(self.col, 0)
        out[r0 : max(self.row + self.height, 0), c0 : max(self.col + self.width, 0)] = True
        return out


@dataclass(frozen=True)
class Ellipse:
    """Axis-aligned ellipse centred on ``(row, col)`` with semi-axes in cells."""

    row: float
    col: float
    radius_rows: float
    radius_cols: float

    def __post_init__(self) -> None:
        check_positive_float("Ellipse.radius_rows", self.radius_rows)
        check_positive_float("Ellipse.radius_cols", self.radius_cols)
        for name in ("row", "col"):
            value = getattr(self, name)
            if not np.isfinite(value):
                raise ValueError(f"Ellipse.{name} must be a finite number, got {value!r}")

    def mask(self, height: int, width: int) -> npt.NDArray[np.bool_]:
        """Cells whose centres lie inside the ellipse on a ``height x width`` grid."""
        rows = (np.arange(height)[:, None] - self.row) / self.radius_rows  # (H, 1)
        cols = (np.arange(width)[None, :] - self.col) / self.radius_cols  # (1, W)
        return bool_mask(rows**2 + cols**2 <= 1.0 + 1e-9)


Shape = Rect | Ellipse


def bool_mask(values: npt.ArrayLike) -> npt.NDArray[np.bool_]:
    """``values`` as a boolean array (a typed helper for mypy)."""
    return np.asarray(values, dtype=bool)


@dataclass(frozen=True)
class MovingObstacle:
    """A shape that translates one cell per ``period`` steps along a track.

    ``waypoints`` are offsets ``(d_row, d_col)`` from the shape's initial position; the
    obstacle walks from one to the next one cell per move (diagonally while both offsets
    differ, then straight). ``mode="bounce"`` walks the waypoints forth and back,
    ``mode="loop"`` returns from the last waypoint to the start and repeats.

    A moving obstacle never moves into a cell that a robot occupies: when its next
    position would cover a robot it waits (and tries again every step) until that
    position is clear. It may overlap static obstacles and other moving obstacles.
    """

    shape: Shape
    waypoints: tuple[Cell, ...]
    period: int = 1
    mode: Literal["bounce", "loop"] = "bounce"

    def __post_init__(self) -> None:
        if not isinstance(self.shape, (Rect, Ellipse)):
            raise ValueError(f"MovingObstacle.shape must be a Rect or an Ellipse, got {type(self.shape).__name__}")
        check_int("MovingObstacle.period", self.period, minimum=1)
        check_choice("MovingObstacle.mode", self.mode, ("bounce", "loop"))
        if len(self.waypoints) == 0:
            raise ValueError("MovingObstacle.waypoints must hold at least one (d_row, d_col) offset")
        for point in self.waypoints:
            if len(point) != 2 or not all(isinstance(v, (int, np.integer)) for v in point):
                raise ValueError(
                    f"MovingObstacle.waypoints entries must be (d_row, d_col) integer pairs, got {point!r}"
                )

    def track(self) -> npt.NDArray[np.int64]:
        """The cyclic sequence of offsets the obstacle takes, shape ``(T, 2)``.

        Entry 0 is ``(0, 0)``; consecutive entries (and the last and the first) differ by
        one Moore move. A track that never leaves ``(0, 0)`` is ``[(0, 0)]``.
        """
        points = [(0, 0), *[(int(r), int(c)) for r, c in self.waypoints]]
        forward = [points[0]]
        for target in points[1:]:
            forward.extend(_walk(forward[-1], target))
        if self.mode == "loop":
            closing = _walk(forward[-1], points[0])
            cycle = forward + closing[:-1]
        else:
            cycle = forward + forward[-2:0:-1]
        return np.array(cycle if cycle else [(0, 0)], dtype=np.int64).reshape(-1, 2)


def _walk(start: Cell, end: Cell) -> list[Cell]:
    """Cells from ``start`` (excluded) to ``end`` (included), one Moore move at a time."""
    r, c = start
    path: list[Cell] = []
    while (r, c) != end:
        r += int(np.sign(end[0] - r))
        c += int(np.sign(end[1] - c))
        path.append((r, c))
    return path


def shifted(mask: npt.NDArray[np.bool_], d_row: int, d_col: int) -> npt.NDArray[np.bool_]:
    """``mask`` translated by ``(d_row, d_col)``; cells pushed past the edge are dropped."""
    height, width = mask.shape
    out = np.zeros_like(mask)
    if abs(d_row) >= height or abs(d_col) >= width:
        return out
    src_r = slice(max(0, -d_row), min(height, height - d_row))
    src_c = slice(max(0, -d_col), min(width, width - d_col))
    dst_r = slice(max(0, d_row), min(height, height + d_row))
    dst_c = slice(max(0, d_col), min(width, width + d_col))
    out[dst_r, dst_c] = mask[src_r, src_c]
    return out


def moving_footprints(
    obstacle: MovingObstacle, height: int, width: int
) -> tuple[npt.NDArray[np.int64], npt.NDArray[np.bool_]]:
    """Track offsets ``(T, 2)`` and the footprint of the shape at each, ``(T, H, W)``.

    Raises:
        ValueError: when the shape leaves the grid at some point of its track (a moving
            obstacle must stay whole on the grid).
    """
    base = obstacle.shape.mask(height, width)
    size = int(base.sum())
    track = obstacle.track()
    frames = np.stack([shifted(base, int(dr), int(dc)) for dr, dc in track])
    if size == 0 or np.any(frames.reshape(len(track), -1).sum(axis=1) != size):
        raise ValueError(
            f"MovingObstacle with shape {obstacle.shape} and waypoints {obstacle.waypoints} "
            f"leaves the {height} x {width} grid (or covers no cell): every position of its "
            "track must lie whole on the grid"
        )
    return track, frames
