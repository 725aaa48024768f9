"""Procedural scenario families: random maps from a seed, always solvable.

The first four families (``rects``, ``ellipses``, ``mixed``, ``moving``) draw obstacles on the
paper's grid and team (21 x 25, two subgroups of five, starts in row 0, nests in rows 19-20)
between rows 3 and 16, so starts and nests stay clear. The harder families (protocol 3) draw
kinds of maps the paper does not have, each on its own grid and team (:data:`FAMILIES` gives
the sizes): concave ``traps`` facing the team, walls with gaps and ``corridors``, serpentine
``mazes``, ``dense`` random cells, ``large`` maps and larger ``teams``. Their episodes are
longer: ``max_steps = max(100, 2 * lower bound + 10)`` (the paper's 100 steps are about
twice its maps' lower bound plus 10), with the lower bound of ``Scenario.makespan_lower_bound``.

A map is accepted only when every robot's nest is reachable from its start on a path that
avoids the static obstacles and every cell any moving obstacle ever covers; otherwise the
generator draws again (from the same seeded stream, so a seed always gives the same map).

Seed ranges, the same for every family:

* training: ``0 <= seed < 1_000_000``;
* held-out: ``1_000_000 <= seed < 1_010_000`` (never used for training; evaluation uses the
  first seeds of this range);
* validation: ``2_000_000 <= seed < 2_010_000`` (learning curves during training; no
  evaluation suite contains them).
"""

from __future__ import annotations

import dataclasses
import zlib
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Literal

import numpy as np

from cellular_ants_env.core.distance import component_labels
from cellular_ants_env.core.geometry import Cell, Ellipse, MovingObstacle, Rect, Shape
from cellular_ants_env.core.scenario import PAPER_PARAMS, Scenario
from cellular_ants_env.errors import check_int
from cellular_ants_env.scenarios.presets import PAPER_HEIGHT, PAPER_NESTS, PAPER_STARTS, PAPER_WIDTH

TRAIN_SEEDS = range(0, 1_000_000)
HELDOUT_SEEDS = range(1_000_000, 1_010_000)
VALIDATION_SEEDS = range(2_000_000, 2_010_000)
ROW_MIN, ROW_MAX = 3, 16  # obstacles live in these rows (inclusive)
MAX_ATTEMPTS = 1000


@dataclass(frozen=True)
class Team:
    """A family's grid and team: ``Scenario`` fields ``height``, ``width``, ``starts``, ``nests``
    and ``group_starts``."""

    height: int
    width: int
    starts: tuple[Cell, ...]
    nests: tuple[tuple[Cell, ...], ...]
    group_starts: tuple[tuple[Cell, ...], ...] = ()

    @property
    def row_max(self) -> int:
        """Last row obstacles may use: three rows clear in front of the nests (16 on the paper's grid)."""
        return self.height - len(self.nests) - 3

    @property
    def columns(self) -> tuple[int, ...]:
        return tuple(c for _, c in self.starts)


def line_team(height: int, width: int, group_size: int, n_groups: int, spacing: int) -> Team:
    """``n_groups`` subgroups of ``group_size`` robots ``spacing`` columns apart, centred in row 0;
    group ``g``'s nests in row ``height - 1 - g`` below the starts (as on the paper's grid)."""
    first = (width - 1 - (group_size - 1) * spacing) // 2
    cols = tuple(first + j * spacing for j in range(group_size))
    return Team(
        height,
        width,
        tuple((0, c) for c in cols),
        tuple(tuple((height - 1 - g, c) for c in cols) for g in range(n_groups)),
    )


PAPER_TEAM = Team(PAPER_HEIGHT, PAPER_WIDTH, PAPER_STARTS, PAPER_NESTS)


@dataclass(frozen=True)
class Draft:
    """One draw of a family: the team and the obstacles."""

    shapes: list[Shape]
    movers: list[MovingObstacle] = field(default_factory=list)
    cells: list[Cell] = field(default_factory=list)
    team: Team = PAPER_TEAM
    release_interval: int = PAPER_PARAMS["release_interval"]


Drawer = Callable[[np.random.Generator], Draft]


def _rect(rng: np.random.Generator) -> Rect:
    height, width = int(rng.integers(1, 5)), int(rng.integers(2, 8))
    row = int(rng.integers(ROW_MIN, ROW_MAX - height + 2))
    col = int(rng.integers(0, PAPER_WIDTH - width + 1))
    return Rect(row, col, height, width)


def _ellipse(rng: np.random.Generator) -> Ellipse:
    ra, rb = float(rng.uniform(1.0, 3.0)), float(rng.uniform(1.5, 4.5))
    row = float(rng.uniform(ROW_MIN + ra, ROW_MAX - ra))
    col = float(rng.uniform(0.0, PAPER_WIDTH - 1.0))
    return Ellipse(round(row, 2), round(col, 2), round(ra, 2), round(rb, 2))


def _draw_rects(rng: np.random.Generator) -> Draft:
    return Draft([_rect(rng) for _ in range(int(rng.integers(1, 5)))])


def _draw_ellipses(rng: np.random.Generator) -> Draft:
    return Draft([_ellipse(rng) for _ in range(int(rng.integers(1, 4)))])


def _draw_mixed(rng: np.random.Generator) -> Draft:
    count = int(rng.integers(2, 6))
    return Draft([_rect(rng) if rng.random() < 0.5 else _ellipse(rng) for _ in range(count)])


def _draw_moving(rng: np.random.Generator) -> Draft:
    static: list[Shape] = [_rect(rng) for _ in range(int(rng.integers(0, 3)))]
    movers = []
    for _ in range(int(rng.integers(1, 3))):
        height, width = int(rng.integers(1, 3)), int(rng.integers(2, 4))
        row = int(rng.integers(ROW_MIN, ROW_MAX - height + 2))
        room_down = ROW_MAX - (row + height - 1)  # rows free below the shape
        if rng.random() < 0.7 or room_down < 2:  # sweep sideways
            col = int(rng.integers(0, PAPER_WIDTH - width - 2))
            span = int(rng.integers(3, min(9, PAPER_WIDTH - width - col) + 1))
            waypoint = (0, span)
        else:  # sweep along the direction of travel
            col = int(rng.integers(0, PAPER_WIDTH - width + 1))
            waypoint = (int(rng.integers(2, room_down + 1)), 0)
        mode: Literal["bounce", "loop"] = "bounce" if rng.random() < 0.7 else "loop"
        movers.append(
            MovingObstacle(
                Rect(row, col, height, width), waypoints=(waypoint,), period=int(rng.integers(1, 4)), mode=mode
            )
        )
    return Draft(static, movers)


# ---------------------------------------------------------------------------- harder families
TRAPS_TEAM = line_team(25, 33, 5, 2, 5)  # columns 6, 11, 16, 21, 26
CORRIDORS_TEAM = line_team(25, 25, 5, 2, 5)  # the paper's columns, 25 rows
MAZES_TEAM = line_team(31, 25, 5, 2, 5)
TRAP_KINDS = ("U", "C", "V")


def _draw_traps(rng: np.random.Generator) -> Draft:
    """A U, C or V opening toward the team, cupping the three centre robots (shifted sideways by
    up to 2 cells, so it may cup two) or all five."""
    team = TRAPS_TEAM
    cols = team.columns
    wide = rng.random() < 0.5
    shift = int(rng.integers(-2, 3))
    if wide:  # holds the whole line
        left, right = cols[0] - int(rng.integers(2, 4)), cols[-1] + int(rng.integers(2, 4))
    else:  # cups the three centre robots
        left, right = cols[1] - int(rng.integers(1, 3)) + shift, cols[3] + int(rng.integers(1, 3)) + shift
    kind = TRAP_KINDS[int(rng.integers(0, 3))]
    depth = int(rng.integers(2, 9))  # rows of the arms above the bottom
    if kind == "V":
        depth = min(depth, (right - left - 3) // 2)
    bottom = int(rng.integers(3 + depth, team.row_max + 1))
    span = right - left + 1
    if kind == "V":  # arms two cells thick, so that no diagonal slips through
        shapes: list[Shape] = [Rect(bottom, left + depth, 1, span - 2 * depth)]
        for k in range(1, depth + 1):
            shapes += [Rect(bottom - k, left + depth - k, 1, 2), Rect(bottom - k, right - depth + k - 1, 1, 2)]
        return Draft(shapes, team=team)
    shapes = [Rect(bottom, left, 1, span), Rect(bottom - depth, left, depth, 1), Rect(bottom - depth, right, depth, 1)]
    if kind == "C":  # lips narrow the opening
        lip = int(rng.integers(1, 4))
        shapes += [Rect(bottom - depth, left, 1, lip + 1), Rect(bottom - depth, right - lip, 1, lip + 1)]
    return Draft(shapes, team=team)


def _wall(row: int, thickness: int, width: int, gaps: list[tuple[int, int]]) -> list[Shape]:
    """A wall across the map (rows ``row .. row + thickness - 1``) with ``(col, width)`` gaps."""
    solid = np.ones(width, dtype=bool)
    for col, w in gaps:
        solid[col : col + w] = False
    edges = np.flatnonzero(np.diff(np.concatenate([[0], solid.astype(np.int8), [0]])))
    return [Rect(row, int(a), thickness, int(b - a)) for a, b in zip(edges[::2], edges[1::2])]


def _draw_corridors(rng: np.random.Generator) -> Draft:
    """1-2 walls across the map, each with 1-3 gaps 1-3 cells wide; a wall 1-8 rows thick makes
    its gaps corridors that long."""
    team = CORRIDORS_TEAM
    shapes: list[Shape] = []
    row = 4 + int(rng.integers(0, 3))
    for _ in range(int(rng.integers(1, 3))):
        room = team.row_max - row + 1
        if room < 1:
            break
        thickness = min(int(rng.integers(1, 9)), room)
        gaps = [(int(rng.integers(0, team.width - 2)), int(rng.integers(1, 4))) for _ in range(int(rng.integers(1, 4)))]
        shapes += _wall(row, thickness, team.width, gaps)
        row += thickness + 2 + int(rng.integers(0, 3))
    return Draft(shapes, team=team)


def _draw_mazes(rng: np.random.Generator) -> Draft:
    """2-4 walls across the map with one gap each (2-3 cells, at most 2 from the edge), at
    alternating ends: a serpentine."""
    team = MAZES_TEAM
    walls = int(rng.integers(2, 5))
    top, bottom = 4, team.row_max
    spacing = (bottom - top) // walls
    east = rng.random() < 0.5
    shapes: list[Shape] = []
    for i in range(walls):
        row = top + i * spacing + int(rng.integers(0, max(1, spacing - 2)))
        w, margin = int(rng.integers(2, 4)), int(rng.integers(0, 3))
        col = team.width - margin - w if east else margin
        shapes += _wall(row, 1, team.width, [(col, w)])
        east = not east
    return Draft(shapes, team=team)


def _draw_dense(rng: np.random.Generator) -> Draft:
    """10-30% of the cells in rows 3-16 of the paper's grid are obstacles, at random."""
    density = float(rng.uniform(0.10, 0.30))
    rows = np.arange(ROW_MIN, ROW_MAX + 1)
    hit = rng.random((len(rows), PAPER_WIDTH)) < density
    cells = [(int(rows[r]), int(c)) for r, c in np.argwhere(hit)]
    return Draft([], cells=cells)


def _shape_in(rng: np.random.Generator, team: Team, scale: float) -> Shape:
    """A rectangle or an ellipse between row 3 and ``team.row_max``, ``scale`` times the size of
    the paper families' shapes."""
    span = team.row_max - ROW_MIN + 1
    if rng.random() < 0.5:
        height = min(int(rng.integers(1, max(2, round(4 * scale)) + 1)), span)
        width = min(int(rng.integers(2, max(3, round(7 * scale)) + 1)), team.width)
        row = int(rng.integers(ROW_MIN, team.row_max - height + 2))
        col = int(rng.integers(0, team.width - width + 1))
        return Rect(row, col, height, width)
    ra: float = min(float(rng.uniform(1.0, 3.0)) * scale, (span - 1) / 2)
    rb = float(rng.uniform(1.5, 4.5)) * scale
    centre_row = float(rng.uniform(ROW_MIN + ra, max(ROW_MIN + ra, team.row_max - ra)))
    centre_col = float(rng.uniform(0.0, team.width - 1.0))
    return Ellipse(round(centre_row, 2), round(centre_col, 2), round(max(ra, 1.0), 2), round(rb, 2))


def _draw_large(rng: np.random.Generator) -> Draft:
    """40-96 rows by 60-96 columns, two subgroups of five 5-10 columns apart, 3-8 rectangles and
    ellipses up to three times the paper families' size."""
    height, width = int(rng.integers(40, 97)), int(rng.integers(60, 97))
    team = line_team(height, width, 5, 2, int(rng.integers(5, 11)))
    scale = float(rng.uniform(1.0, 3.0))
    return Draft([_shape_in(rng, team, scale) for _ in range(int(rng.integers(3, 9)))], team=team)


def _draw_teams(rng: np.random.Generator) -> Draft:
    """2-3 subgroups of 5-9 robots, 2-5 columns apart, on 21-29 rows, with 1-4 rectangles and
    ellipses."""
    size, groups, spacing = int(rng.integers(5, 10)), int(rng.integers(2, 4)), int(rng.integers(2, 6))
    width = max(PAPER_WIDTH, (size - 1) * spacing + 1 + 2 * int(rng.integers(2, 6)))
    team = line_team(int(rng.integers(21, 30)), width, size, groups, spacing)
    return Draft([_shape_in(rng, team, 1.0) for _ in range(int(rng.integers(1, 5)))], team=team)


# ---------------------------------------------------------------------------- kinds of protocol 4
#: The grid of most protocol-4 families: 27 x 29 cells, two subgroups of five 5 columns apart.
KIND_TEAM = line_team(27, 29, 5, 2, 5)  # columns 4, 9, 14, 19, 24


def _cells_of(mask: np.ndarray, top: int = 0) -> list[Cell]:
    """The ``True`` cells of ``mask`` (rows from ``top``) as obstacle cells."""
    return [(int(r) + top, int(c)) for r, c in np.argwhere(mask)]


def _draw_rooms(rng: np.random.Generator) -> Draft:
    """An office floor: 2-3 rows of 3-4 rooms between 1-cell walls, doors 1-2 cells wide (a
    spanning tree of doors plus a few more), one to three doors into and out of the floor."""
    team = KIND_TEAM
    top, bottom = 3, team.row_max
    rows, cols = int(rng.integers(2, 4)), int(rng.integers(3, 5))
    walls_r = np.linspace(top, bottom, rows + 1).round().astype(int)
    walls_c = np.linspace(-1, team.width, cols + 1).round().astype(int)
    mask = np.zeros((team.height, team.width), dtype=bool)
    mask[walls_r, :] = True
    inner = walls_c[1:-1]
    mask[top : bottom + 1, inner] = True

    def door_h(row: int, c0: int, c1: int) -> None:  # a door in the horizontal wall ``row``, columns c0..c1
        w = int(rng.integers(1, 3))
        col = int(rng.integers(c0 + 1, max(c0 + 2, c1 - w + 1)))
        mask[row, col : min(col + w, c1)] = False

    def door_v(col: int, r0: int, r1: int) -> None:
        h = int(rng.integers(1, 3))
        row = int(rng.integers(r0 + 1, max(r0 + 2, r1 - h + 1)))
        mask[row : min(row + h, r1), col] = False

    for _ in range(int(rng.integers(1, 4))):  # doors into the floor (top) and out of it (bottom)
        k = int(rng.integers(0, cols))
        door_h(int(walls_r[0]), int(walls_c[k]), int(walls_c[k + 1]))
    for _ in range(int(rng.integers(1, 4))):
        k = int(rng.integers(0, cols))
        door_h(int(walls_r[-1]), int(walls_c[k]), int(walls_c[k + 1]))
    # rooms joined by a random spanning tree of doors, then a few extra doors
    rooms = [(i, j) for i in range(rows) for j in range(cols)]
    joined, edges = {rooms[int(rng.integers(len(rooms)))]}, []
    while len(joined) < len(rooms):
        i, j = sorted(joined)[int(rng.integers(len(joined)))]
        di, dj = [(0, 1), (1, 0), (0, -1), (-1, 0)][int(rng.integers(4))]
        if (i + di, j + dj) in rooms and (i + di, j + dj) not in joined:
            joined.add((i + di, j + dj))
            edges.append(((i, j), (i + di, j + dj)))
    for _ in range(int(rng.integers(0, 3))):
        i, j = rooms[int(rng.integers(len(rooms)))]
        di, dj = [(0, 1), (1, 0)][int(rng.integers(2))]
        if (i + di, j + dj) in rooms:
            edges.append(((i, j), (i + di, j + dj)))
    for (i, j), (k, m) in edges:
        if i == k:  # side by side: a door in the vertical wall between them
            door_v(int(walls_c[max(j, m)]), int(walls_r[i]), int(walls_r[i + 1]))
        else:
            door_h(int(walls_r[max(i, k)]), int(walls_c[j]), int(walls_c[j + 1]))
    return Draft([], cells=_cells_of(mask), team=team)


def _draw_caves(rng: np.random.Generator) -> Draft:
    """Cellular-automaton caves: 40-50% random rock smoothed 4 times (a cell is rock when 5 or
    more of its 9-cell block are), between row 3 and three rows in front of the nests."""
    team = KIND_TEAM
    band = team.row_max - 3 + 1
    rock = rng.random((band, team.width)) < float(rng.uniform(0.40, 0.50))
    for _ in range(4):
        padded = np.pad(rock, 1, constant_values=True)
        count = np.zeros((band, team.width), dtype=np.int64)
        for dr in (-1, 0, 1):
            for dc in (-1, 0, 1):
                count += padded[1 + dr : 1 + dr + band, 1 + dc : 1 + dc + team.width]
        rock = count >= 5
    return Draft([], cells=_cells_of(rock, 3), team=team)


def _draw_combs(rng: np.random.Generator) -> Draft:
    """A wall across the map with one gap near an end, and above it teeth hanging toward the
    team every 2-4 columns: dead-end pockets 3-7 rows deep right on the way; 1-2 such combs."""
    team = KIND_TEAM
    mask = np.zeros((team.height, team.width), dtype=bool)
    row, above = int(rng.integers(9, 12)), 1  # ``above``: the wall before (row 1: none)
    for _ in range(int(rng.integers(1, 3))):
        if row > team.row_max:
            break
        depth = min(int(rng.integers(3, 8)), row - above - 3)  # two free rows under the wall above
        pitch = int(rng.integers(2, 5))
        gap_w = int(rng.integers(1, 3))
        east = rng.random() < 0.5
        gap = team.width - gap_w if east else 0
        mask[row, :] = True
        mask[row, gap : gap + gap_w] = False
        for col in range(int(rng.integers(1, pitch + 1)), team.width, pitch):
            if not (gap - 1 <= col <= gap + gap_w):
                mask[row - depth : row, col] = True
        above = row
        row += depth + int(rng.integers(3, 6))
    return Draft([], cells=_cells_of(mask), team=team)


def _draw_bottlenecks(rng: np.random.Generator) -> Draft:
    """An hourglass: 1-2 walls across the map, each pierced by a single 1-cell gap, funnelled by
    diagonal walls 2-5 rows tall on both sides; the whole team passes one cell at a time."""
    team = KIND_TEAM
    mask = np.zeros((team.height, team.width), dtype=bool)
    row, above = int(rng.integers(9, 13)), 1  # ``above``: the last row of the wall before (1: none)
    for _ in range(int(rng.integers(1, 3))):
        if row > team.row_max - 1:
            break
        thick = int(rng.integers(1, 3))
        gap = int(rng.integers(3, team.width - 3))
        mask[row : row + thick, :] = True
        mask[row : row + thick, gap] = False
        funnel = min(int(rng.integers(2, 6)), row - above - 3)
        for k in range(1, funnel + 1):  # two-cell-thick diagonals: no corner slips through
            for col in (gap - 1 - k, gap - k, gap + k, gap + 1 + k):
                if 0 <= col < team.width and col != gap:
                    mask[row - k, col] = True
        above = row + thick - 1
        row += thick + funnel + int(rng.integers(3, 6))
    return Draft([], cells=_cells_of(mask), team=team)


#: The team of ``boxed_starts``: starts in row 4, inside a box.
BOXED_TEAM = Team(27, 29, tuple((4, c) for c in (4, 9, 14, 19, 24)), KIND_TEAM.nests)


def _draw_boxed_starts(rng: np.random.Generator) -> Draft:
    """The starts inside a box whose only door (1-2 cells) faces away from the nests (in its
    top or, half the time, its side, up to the box's mid-height), and 0-3 rectangles beyond."""
    team = BOXED_TEAM
    mask = np.zeros((team.height, team.width), dtype=bool)
    left, right = int(rng.integers(1, 4)), team.width - 1 - int(rng.integers(1, 4))
    top, bottom = int(rng.integers(1, 3)), int(rng.integers(6, 9))
    mask[top, left : right + 1] = mask[bottom, left : right + 1] = True
    mask[top : bottom + 1, left] = mask[top : bottom + 1, right] = True
    w = int(rng.integers(1, 3))
    if rng.random() < 0.5:  # a door in the top wall
        col = int(rng.integers(left + 1, right - w + 1))
        mask[top, col : col + w] = False
    else:  # a door in a side wall, in its upper half
        side = left if rng.random() < 0.5 else right
        row = int(rng.integers(top + 1, max(top + 2, (top + bottom) // 2 + 1)))
        mask[row : row + w, side] = False
    shapes: list[Shape] = []
    for _ in range(int(rng.integers(0, 4))):
        height, width = int(rng.integers(1, 4)), int(rng.integers(2, 8))
        row = int(rng.integers(bottom + 2, team.row_max - height + 2))
        shapes.append(Rect(row, int(rng.integers(0, team.width - width + 1)), height, width))
    return Draft(shapes, cells=_cells_of(mask), team=team)


def _draw_bays(rng: np.random.Generator) -> Draft:
    """Every nest column in a parking bay: walls between the bays from the nests up 3-5 rows, the
    bays open at the top or, for some, by a turn (an L); 1-3 rectangles in the open field."""
    team = KIND_TEAM
    mask = np.zeros((team.height, team.width), dtype=bool)
    cols = team.columns
    depth = int(rng.integers(3, 6))
    first = team.height - len(team.nests) - depth + 1  # the bay's mouth row
    for col in cols:
        mask[first:, col - 1] = mask[first:, col + 1] = True
        if rng.random() < 0.4:  # an L: the mouth is closed and opened on one side, a row down
            mask[first, col] = True
            side = col - 1 if rng.random() < 0.5 else col + 1
            mask[first + 1, side] = False
            mask[first, side] = True
    shapes: list[Shape] = []
    for _ in range(int(rng.integers(1, 4))):
        height, width = int(rng.integers(1, 4)), int(rng.integers(2, 8))
        row = int(rng.integers(3, first - height - 1))
        shapes.append(Rect(row, int(rng.integers(0, team.width - width + 1)), height, width))
    return Draft(shapes, cells=_cells_of(mask), team=team)


def _draw_pillars(rng: np.random.Generator) -> Draft:
    """A forest of 1x1 or 2x2 pillars on a lattice of pitch 2-4 with jitter, a few missing."""
    team = KIND_TEAM
    mask = np.zeros((team.height, team.width), dtype=bool)
    pitch, size = int(rng.integers(2, 5)), int(rng.integers(1, 3))
    pitch = max(pitch, size + 1)
    for row in range(3, team.row_max - size + 2, pitch):
        for col in range(int(rng.integers(0, pitch)), team.width - size + 1, pitch):
            if rng.random() < 0.15:
                continue
            r = min(max(3, row + int(rng.integers(-1, 2)) * (pitch > 2)), team.row_max - size + 1)
            mask[r : r + size, col : col + size] = True
    return Draft([], cells=_cells_of(mask), team=team)


def _draw_warehouse(rng: np.random.Generator) -> Draft:
    """Shelf rows: 2-4 bands of shelves 1-2 rows thick, cut into racks 4-9 cells long by
    aisles 1-2 cells wide, the aisles of one band offset from the next."""
    team = KIND_TEAM
    mask = np.zeros((team.height, team.width), dtype=bool)
    bands = int(rng.integers(2, 5))
    rows = np.linspace(4, team.row_max - 1, bands).round().astype(int)
    for row in rows:
        thick = int(rng.integers(1, 3))
        col = int(rng.integers(0, 4))
        while col < team.width:
            length = int(rng.integers(4, 10))
            mask[row : row + thick, col : col + length] = True
            col += length + int(rng.integers(1, 3))
    return Draft([], cells=_cells_of(mask), team=team)


#: The team of ``labyrinths``: starts in row 0, the nests at the centre of the rings.
LABYRINTH_TEAM = Team(
    33, 33, tuple((0, c) for c in (8, 12, 16, 20, 24)), (tuple((17, c) for c in (12, 14, 16, 18, 20)),)
)


#: The team of ``crossings``: group 0 in row 0 bound south, group 1 in column 0 bound east.
CROSS_TEAM = Team(
    27,
    29,
    KIND_TEAM.starts,
    (tuple((26, c) for _, c in KIND_TEAM.starts), tuple((r, 28) for r in (3, 8, 13, 18, 23))),
    (KIND_TEAM.starts, tuple((r, 0) for r in (3, 8, 13, 18, 23))),
)


def _draw_crossings(rng: np.random.Generator) -> Draft:
    """Two subgroups whose paths cross: group 0 (a row) from the north bound south, group 1 (a
    column) from the west bound east, released 0-10 steps apart. Half the maps funnel both
    through a crossroads (a band 2-4 cells wide each way between four blocks), the others hold
    2-5 rectangles in the middle."""
    team = CROSS_TEAM
    mask = np.zeros((team.height, team.width), dtype=bool)
    if rng.random() < 0.5:
        width = int(rng.integers(2, 5))
        row, col = int(rng.integers(8, 16)), int(rng.integers(8, 18))
        mask[3:24, 3:26] = True
        mask[row : row + width, 3:26] = False
        mask[3:24, col : col + width] = False
    else:
        for _ in range(int(rng.integers(2, 6))):
            h, w = int(rng.integers(1, 5)), int(rng.integers(1, 5))
            r, c = int(rng.integers(4, 23 - h)), int(rng.integers(4, 25 - w))
            mask[r : r + h, c : c + w] = True
    return Draft([], cells=_cells_of(mask), team=team, release_interval=int(rng.integers(0, 11)))


def _draw_labyrinths(rng: np.random.Generator) -> Draft:
    """2-3 concentric rectangular rings around the nests at the map's centre, each with one
    opening 1-2 cells wide on a side drawn at random (never the side of the ring inside it)."""
    team = LABYRINTH_TEAM
    mask = np.zeros((team.height, team.width), dtype=bool)
    last = -1
    for k in range(int(rng.integers(2, 4))):
        top, bottom, left, right = 15 - 3 * k, 19 + 3 * k, 10 - 3 * k, 22 + 3 * k
        mask[top, left : right + 1] = mask[bottom, left : right + 1] = True
        mask[top : bottom + 1, left] = mask[top : bottom + 1, right] = True
        side = int(rng.integers(4))
        while side == last:
            side = int(rng.integers(4))
        last = side
        w = int(rng.integers(1, 3))
        if side in (0, 1):  # top or bottom
            col = int(rng.integers(left + 1, right - w + 1))
            mask[top if side == 0 else bottom, col : col + w] = False
        else:
            row = int(rng.integers(top + 1, bottom - w + 1))
            mask[row : row + w, left if side == 2 else right] = False
    return Draft([], cells=_cells_of(mask), team=team)


def _draw_diagonals(rng: np.random.Generator) -> Draft:
    """1-3 diagonal walls across the map at 45 degrees, each solid (two cells thick) or leaky
    (one cell thick: its cells touch only at corners, passable with corner cutting), with 0-1
    gaps."""
    team = KIND_TEAM
    mask = np.zeros((team.height, team.width), dtype=bool)
    for _ in range(int(rng.integers(1, 4))):
        solid = rng.random() < 0.5
        row0 = int(rng.integers(3, team.row_max - 3))
        length = int(rng.integers(8, 20))
        col0 = int(rng.integers(0, team.width - 4))
        down = rng.random() < 0.5  # toward the east: down-right or up-right
        gap = int(rng.integers(0, length)) if rng.random() < 0.5 else -1
        for k in range(length):
            r, c = row0 + (k if down else -k), col0 + k
            if not (3 <= r <= team.row_max and 0 <= c < team.width) or abs(k - gap) <= 1:
                continue
            mask[r, c] = True
            if solid and c + 1 < team.width:
                mask[r, c + 1] = True
    return Draft([], cells=_cells_of(mask), team=team)


@dataclass(frozen=True)
class Family:
    """A procedural family: ``make(seed)`` builds map ``seed``; seed ranges are disjoint."""

    name: str
    description: str
    draw: Drawer
    train_seeds: range = TRAIN_SEEDS
    heldout_seeds: range = HELDOUT_SEEDS
    validation_seeds: range = VALIDATION_SEEDS
    #: Every map has the same size and team (so an env can draw a new one at every reset).
    fixed_shape: bool = True
    #: ``max_steps = max(100, 2 * lower bound + 10)`` instead of the paper's 100.
    longer: bool = False
    #: False for the out-of-distribution kinds: no training seeds, never drawn for training.
    trainable: bool = True

    def check_seed(self, seed: int) -> int:
        """``seed`` if it lies in one of the family's seed ranges, else ``ValueError``."""
        seed = check_int(f"{self.name} seed", seed, minimum=0)
        if not self.trainable and seed in self.train_seeds:
            raise ValueError(
                f"{self.name} is an out-of-distribution family: it has no training maps (seed {seed}); "
                f"allowed: held-out {self.heldout_seeds.start}..{self.heldout_seeds.stop - 1}, "
                f"validation {self.validation_seeds.start}..{self.validation_seeds.stop - 1}"
            )
        if not any(seed in r for r in (self.train_seeds, self.heldout_seeds, self.validation_seeds)):
            ranges = ", ".join(
                f"{kind} {r.start}..{r.stop - 1}"
                for kind, r in (
                    ("training", self.train_seeds),
                    ("held-out", self.heldout_seeds),
                    ("validation", self.validation_seeds),
                )
            )
            raise ValueError(f"{self.name} seed must lie in one of the seed ranges ({ranges}), got {seed}")
        return seed

    def make(self, seed: int) -> Scenario:
        """Scenario number ``seed`` of the family (deterministic, solvable)."""
        seed = self.check_seed(seed)
        key = zlib.crc32(self.name.encode())  # stable across processes (unlike hash())
        rng = np.random.default_rng([key, seed])
        for _ in range(MAX_ATTEMPTS):
            draft = self.draw(rng)
            team = draft.team
            try:
                scenario = Scenario(
                    name=f"{self.name}/{seed}",
                    height=team.height,
                    width=team.width,
                    starts=team.starts,
                    nests=team.nests,
                    group_starts=team.group_starts,
                    release_interval=draft.release_interval,
                    obstacles=tuple(draft.shapes),
                    obstacle_cells=tuple(draft.cells),
                    moving_obstacles=tuple(draft.movers),
                    description=self.description,
                )
                if self.longer:
                    steps = max(PAPER_PARAMS["max_steps"], 2 * scenario.makespan_lower_bound + 10)
                    scenario = dataclasses.replace(scenario, max_steps=steps)
            except ValueError:
                continue  # unreachable nest or a mover over a start/nest: draw again
            if _clear_of_movers(scenario):
                return scenario
        raise RuntimeError(f"family {self.name!r} found no solvable map for seed {seed} in {MAX_ATTEMPTS} draws")


def _clear_of_movers(scenario: Scenario) -> bool:
    """Every nest reachable from its start avoiding all cells the moving obstacles sweep."""
    if not scenario.moving_obstacles:
        return True
    blocked = scenario.static_mask | scenario.swept()
    labels = component_labels(~blocked)
    starts, nests = scenario.robot_starts, scenario.robot_nests
    start_labels = labels[starts[:, 0], starts[:, 1]]
    return bool(np.all((start_labels >= 0) & (start_labels == labels[nests[:, 0], nests[:, 1]])))


FAMILIES = {
    f.name: f
    for f in (
        Family("rects", "1-4 random rectangles on the paper's grid and team.", _draw_rects),
        Family("ellipses", "1-3 random ellipses on the paper's grid and team.", _draw_ellipses),
        Family("mixed", "2-5 random rectangles and ellipses on the paper's grid and team.", _draw_mixed),
        Family(
            "moving",
            "0-2 static rectangles and 1-2 moving rectangles (sweeping sideways or along the "
            "travel direction, one cell per 1-3 steps) on the paper's grid and team.",
            _draw_moving,
        ),
        Family(
            "traps",
            "A U, C or V obstacle opening toward the team (2-8 rows deep), cupping the three centre "
            "robots or the whole line, on 25 x 33 cells.",
            _draw_traps,
            longer=True,
        ),
        Family(
            "corridors",
            "1-2 walls across the map with 1-3 gaps 1-3 cells wide; a wall up to 8 rows thick makes "
            "its gaps corridors, on 25 x 25 cells.",
            _draw_corridors,
            longer=True,
        ),
        Family(
            "mazes",
            "2-4 walls across the map with a gap at alternating ends (a serpentine), on 31 x 25 cells.",
            _draw_mazes,
            longer=True,
        ),
        Family(
            "dense",
            "10-30% random obstacle cells between rows 3 and 16 of the paper's grid and team.",
            _draw_dense,
            longer=True,
        ),
        Family(
            "large",
            "40-96 x 60-96 cells, two subgroups of five 5-10 columns apart, 3-8 rectangles and "
            "ellipses up to three times the paper families' size.",
            _draw_large,
            fixed_shape=False,
            longer=True,
        ),
        Family(
            "teams",
            "2-3 subgroups of 5-9 robots 2-5 columns apart on 21-29 x 25+ cells, 1-4 rectangles and ellipses.",
            _draw_teams,
            fixed_shape=False,
            longer=True,
        ),
        Family(
            "rooms",
            "An office floor: 2-3 rows of 3-4 rooms between 1-cell walls with 1-2 cell doors (a spanning "
            "tree of doors and a few more), 1-3 doors in and out, on 27 x 29 cells.",
            _draw_rooms,
            longer=True,
        ),
        Family(
            "caves",
            "Cellular-automaton caves: 40-50% random rock smoothed four times (rock where 5 of a "
            "cell's 9-cell block are), on 27 x 29 cells.",
            _draw_caves,
            longer=True,
        ),
        Family(
            "combs",
            "1-2 walls across with one gap near an end, and teeth every 2-4 columns above them: dead-end "
            "pockets 3-7 rows deep on the way, on 27 x 29 cells.",
            _draw_combs,
            longer=True,
        ),
        Family(
            "bottlenecks",
            "1-2 walls across, each with a single 1-cell gap funnelled by solid diagonals: the team "
            "passes one robot at a time, on 27 x 29 cells.",
            _draw_bottlenecks,
            longer=True,
        ),
        Family(
            "boxed_starts",
            "The starts (row 4) inside a box whose only door faces away from the nests (top, or the "
            "upper half of a side), 0-3 rectangles beyond, on 27 x 29 cells.",
            _draw_boxed_starts,
            longer=True,
        ),
        Family(
            "bays",
            "Every nest column in a 1-cell parking bay 3-5 rows deep, some entered by a turn (an L), "
            "1-3 rectangles in the field, on 27 x 29 cells.",
            _draw_bays,
            longer=True,
        ),
        Family(
            "pillars",
            "A forest of 1x1 or 2x2 pillars on a lattice of pitch 2-4 with jitter, on 27 x 29 cells.",
            _draw_pillars,
            longer=True,
        ),
        Family(
            "warehouse",
            "2-4 bands of shelves 1-2 rows thick cut into racks 4-9 long by aisles 1-2 wide, on 27 x 29 cells.",
            _draw_warehouse,
            longer=True,
        ),
        Family(
            "crossings",
            "Two subgroups whose paths cross: one from the north, one (a column) from the west, "
            "released 0-10 steps apart, through a crossroads 2-4 cells wide or around 2-5 "
            "rectangles, on 27 x 29 cells.",
            _draw_crossings,
            longer=True,
        ),
        Family(
            "labyrinths",
            "Out of distribution (no training maps): 2-3 concentric rings with one opening each "
            "around the nests at the centre, one subgroup of five, on 33 x 33 cells.",
            _draw_labyrinths,
            longer=True,
            trainable=False,
        ),
        Family(
            "diagonals",
            "Out of distribution (no training maps): 1-3 diagonal walls at 45 degrees, solid or leaky "
            "(cells touching at corners only), on 27 x 29 cells.",
            _draw_diagonals,
            longer=True,
            trainable=False,
        ),
    )
}
#: The families of protocols 1 and 2, on the paper's grid and team.
PAPER_FAMILIES: tuple[str, ...] = ("rects", "ellipses", "mixed", "moving")
#: The harder families of protocol 3.
HARD_FAMILIES: tuple[str, ...] = ("traps", "corridors", "mazes", "dense", "large", "teams")
#: The kinds of maps protocol 4 adds, each with training, held-out and validation seeds.
KIND_FAMILIES: tuple[str, ...] = (
    "rooms",
    "caves",
    "combs",
    "bottlenecks",
    "boxed_starts",
    "bays",
    "pillars",
    "warehouse",
    "crossings",
)
#: Kinds of protocol 4 that nothing trains on (no training seeds): its out-of-distribution block.
OOD_FAMILIES: tuple[str, ...] = ("labyrinths", "diagonals")
