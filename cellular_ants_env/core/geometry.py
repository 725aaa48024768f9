"""Obstacle shapes, their rasterisation onto cells, and moving-obstacle tracks (numpy only).

A cell ``(r, c)`` belongs to a shape when the cell's centre ``(r, c)`` lies inside it: a
``Rect`` covers rows ``row .. row + height - 1`` and columns ``col .. col + width - 1``; an
``Ellipse`` covers the cells with ``((r - r0) / a) ** 2 + ((c - c0) / b) ** 2 <= 1``.
"""

from __future__ import annotations

import itertools
from dataclasses import dataclass
from typing import Literal

import numpy as np
import numpy.typing as npt

from cellular_ants_env.errors import check_choice, check_float, check_int, check_positive_float

Cell = tuple[int, int]

#: Bounds of a moving obstacle, checked at construction: steps per move, waypoints, how far a
#: waypoint lies from the start (twice the largest grid side), positions of the whole track.
MAX_PERIOD = 10_000_000
MAX_WAYPOINTS = 10_000
MAX_OFFSET = 4096
MAX_TRACK = 100_000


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
            check_float(f"Ellipse.{name}", getattr(self, name))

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
        check_int("MovingObstacle.period", self.period, minimum=1, maximum=MAX_PERIOD)
        check_choice("MovingObstacle.mode", self.mode, ("bounce", "loop"))
        if not isinstance(self.waypoints, (tuple, list)) or not 1 <= len(self.waypoints) <= MAX_WAYPOINTS:
            raise ValueError(
                f"MovingObstacle.waypoints must hold at least one and at most {MAX_WAYPOINTS} (d_row, d_col) "
                f"offsets, got {self.waypoints!r}"[:300]
            )
        points = []
        for point in self.waypoints:
            if (
                not isinstance(point, (tuple, list))
                or len(point) != 2
                or not all(isinstance(v, (int, np.integer)) and not isinstance(v, bool) for v in point)
            ):
                raise ValueError(
                    f"MovingObstacle.waypoints entries must be (d_row, d_col) integer pairs, got {point!r}"[:300]
                )
            if max(abs(int(v)) for v in point) > MAX_OFFSET:
                raise ValueError(
                    f"MovingObstacle.waypoints entry {tuple(int(v) for v in point)} lies more than {MAX_OFFSET} "
                    "cells from the shape's position (no grid is that large)"
                )
            points.append((int(point[0]), int(point[1])))
        object.__setattr__(self, "waypoints", tuple(points))
        if self.track_length() > MAX_TRACK:
            raise ValueError(
                f"MovingObstacle's track has {self.track_length():,} positions; at most {MAX_TRACK:,} "
                "(fewer or nearer waypoints)"
            )

    def track_length(self) -> int:
        """The number of positions of :meth:`track`, counted without building it."""
        points = [(0, 0), *self.waypoints]
        legs = [max(abs(b[0] - a[0]), abs(b[1] - a[1])) for a, b in itertools.pairwise(points)]
        forward = sum(legs)
        if self.mode == "loop":
            closing = max(abs(points[-1][0]), abs(points[-1][1]))
            return forward + max(closing, 1)
        return max(2 * forward, 1)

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


def moving_cells(
    obstacle: MovingObstacle, height: int, width: int
) -> tuple[npt.NDArray[np.int64], npt.NDArray[np.int64]]:
    """Track offsets ``(T, 2)`` and the ``(row, col)`` cells the shape covers at each,
    ``(T, F, 2)`` (``F`` cells of the shape), without a grid per position.

    Raises:
        ValueError: when the shape leaves the grid at some point of its track (checked on its
            bounding box before anything per position is built: a moving obstacle must stay
            whole on the grid), or covers no cell.
    """
    base = np.argwhere(obstacle.shape.mask(height, width)).astype(np.int64)  # (F, 2)
    track = obstacle.track()
    whole = _whole_cells(obstacle.shape)
    if len(base) == 0 or whole is None or len(base) != whole:
        _leaves(obstacle, height, width)
    low, high = base.min(axis=0) + track.min(axis=0), base.max(axis=0) + track.max(axis=0)
    if low.min() < 0 or high[0] >= height or high[1] >= width:
        _leaves(obstacle, height, width)
    cells = base[None, :, :] + track[:, None, :]
    return track, cells


def shape_cells(shape: Shape) -> int:
    """An upper bound on the cells ``shape`` covers (its bounding box), without rasterising it."""
    if isinstance(shape, Rect):
        return shape.height * shape.width
    return (int(2 * shape.radius_rows) + 1) * (int(2 * shape.radius_cols) + 1)


def _whole_cells(shape: Shape) -> int | None:
    """Cells of ``shape`` on an unbounded grid (a Rect's area; an Ellipse's count on a grid
    around it), to tell whether the grid cuts it; None when it is too large to count."""
    if isinstance(shape, Rect):
        return shape.height * shape.width
    r0, c0 = int(np.floor(shape.row - shape.radius_rows)) - 1, int(np.floor(shape.col - shape.radius_cols)) - 1
    h, w = int(2 * shape.radius_rows) + 4, int(2 * shape.radius_cols) + 4
    if h * w > 2**24:
        return None
    moved = Ellipse(shape.row - r0, shape.col - c0, shape.radius_rows, shape.radius_cols)
    return int(moved.mask(h, w).sum())


def _leaves(obstacle: MovingObstacle, height: int, width: int) -> None:
    raise ValueError(
        f"MovingObstacle with shape {obstacle.shape} and waypoints {obstacle.waypoints} "[:400]
        + f"leaves the {height} x {width} grid (or covers no cell): every position of its "
        "track must lie whole on the grid"
    )
