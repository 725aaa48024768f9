"""The ``Scenario``: a frozen, validated description of one map and its team (numpy only).

A team is ``n_groups`` subgroups of ``group_size`` robots in a straight-line formation.
Formation slot ``j`` of every subgroup starts from ``starts[j]`` (or, when ``group_starts`` is
given, slot ``j`` of group ``g`` from ``group_starts[g][j]``: groups that enter from different
sides); robot ``i`` belongs to
group ``i // group_size`` and slot ``i % group_size``; group ``g`` is released at step
``g * release_interval`` (group 0 is on the grid at reset). ``nests[g][j]`` is the nest of
slot ``j`` of group ``g``. Slots are numbered left to right (west to east) on the map.
"""

from __future__ import annotations

import math
import textwrap
from dataclasses import dataclass, field
from functools import cached_property
from typing import Any

import numpy as np
import numpy.typing as npt

from cellular_ants_env.core.assignment import bottleneck_assignment
from cellular_ants_env.core.distance import GEODESIC_CELL_BUDGET, component_labels, distance_fields
from cellular_ants_env.core.geometry import Cell, Ellipse, MovingObstacle, Rect, Shape, moving_cells, shape_cells
from cellular_ants_env.errors import check_int

#: The paper's parameters (Sect. 9.3.2), the defaults of every scenario.
PAPER_PARAMS: dict[str, int] = {
    "release_interval": 25,
    "levels": 10,
    "evaporation_period": 10,
    "max_steps": 100,
}

ASCII_CHARS = {".": "free", "#": "obstacle", "S": "start", "N": "nest"}
#: Per-group cells of ``from_ascii``: ``GROUP_START_CHARS[g]`` a start of group ``g``,
#: ``GROUP_NEST_CHARS[g]`` a nest of group ``g`` (up to 9 groups).
GROUP_START_CHARS = "abcdefghi"
GROUP_NEST_CHARS = "ABCDEFGHI"

#: Upper bounds of a scenario, checked before anything is allocated. The paper's maps are 21 x 25
#: (Webots 70 x 70); the scaling runs go to 512 x 512 and 10,000 robots.
MAX_SIDE = 2048  # rows or columns
MAX_ROBOTS = 100_000
MAX_LEVELS = 1000  # and robots + levels + 2 must fit the int16 state codes
MAX_EVAPORATION_PERIOD = 10_000
MAX_STEPS = 10_000_000
#: The pheromone table has levels x evaporation_period entries at most this many.
MAX_PHEROMONE_TABLE = 1_000_000
#: The moving obstacles' footprints (positions of a track x cells of its shape, summed) at most.
MAX_MOVER_CELLS = 2**24


@dataclass(frozen=True)
class Scenario:
    """One map, its obstacles and its team. Validated on construction.

    Attributes:
        name: identifier used in records and renders.
        height, width: grid size in cells.
        starts: ``(row, col)`` start cell of each formation slot, left to right (group 0's).
        group_starts: empty (every group starts from ``starts``), or one tuple of start cells
            per group, ``group_starts[g][j]`` for slot ``j`` of group ``g``; its first entry is
            ``starts``. A start cell may be shared by groups, never by two slots of a group, and
            lies on no nest. Slots of a group are numbered from ``group_starts[g][0]`` to its
            last start cell: that line is the group's formation axis.
        nests: ``nests[g][j]`` is the nest cell of slot ``j`` of group ``g``.
        obstacles: static rectangles and ellipses, rasterised onto cells.
        obstacle_cells: further static obstacle cells (e.g. from an ASCII map).
        moving_obstacles: shapes that translate along a track (see ``MovingObstacle``).
        release_interval: steps between the releases of consecutive groups.
        levels: number of pheromone levels L (the top level is L).
        evaporation_period: steps for a pheromone cell to lose one level.
        max_steps: default episode length (truncation).
        description: free text for docs and renders.
    """

    name: str
    height: int
    width: int
    starts: tuple[Cell, ...]
    nests: tuple[tuple[Cell, ...], ...]
    obstacles: tuple[Shape, ...] = ()
    obstacle_cells: tuple[Cell, ...] = ()
    moving_obstacles: tuple[MovingObstacle, ...] = ()
    release_interval: int = PAPER_PARAMS["release_interval"]
    levels: int = PAPER_PARAMS["levels"]
    evaporation_period: int = PAPER_PARAMS["evaporation_period"]
    max_steps: int = PAPER_PARAMS["max_steps"]
    description: str = field(default="", compare=False)
    group_starts: tuple[tuple[Cell, ...], ...] = ()

    # ------------------------------------------------------------------ validation
    def __post_init__(self) -> None:
        if not isinstance(self.name, str) or not self.name:
            raise ValueError(f"Scenario.name must be a non-empty string, got {self.name!r}")
        if not isinstance(self.description, str):
            raise ValueError(f"Scenario.description must be a string, got {self.description!r}")
        check_int("Scenario.height", self.height, minimum=1, maximum=MAX_SIDE)
        check_int("Scenario.width", self.width, minimum=1, maximum=MAX_SIDE)
        check_int("Scenario.levels", self.levels, minimum=1, maximum=MAX_LEVELS)
        check_int("Scenario.evaporation_period", self.evaporation_period, minimum=1, maximum=MAX_EVAPORATION_PERIOD)
        if self.levels * self.evaporation_period > MAX_PHEROMONE_TABLE:
            raise ValueError(
                f"Scenario.levels x evaporation_period = {self.levels * self.evaporation_period} is more than "
                f"{MAX_PHEROMONE_TABLE:,} (a cell keeps its pheromone that many steps); allowed: at most that"
            )
        check_int("Scenario.max_steps", self.max_steps, minimum=1, maximum=MAX_STEPS)
        check_int("Scenario.release_interval", self.release_interval, minimum=0, maximum=MAX_STEPS)
        for attr in ("starts", "nests", "obstacles", "obstacle_cells", "moving_obstacles", "group_starts"):
            object.__setattr__(self, attr, _as_tuple(attr, getattr(self, attr)))
        if len(self.starts) == 0:
            raise ValueError("Scenario.starts must hold at least one start cell, got none")
        robots = len(self.starts) * len(self.nests)
        if robots > MAX_ROBOTS:
            raise ValueError(f"Scenario: {robots} robots is more than allowed ({MAX_ROBOTS:,})")
        if robots + self.levels + 2 > np.iinfo(np.int16).max:
            raise ValueError(
                f"Scenario.levels={self.levels} with {robots} robots needs state codes up to "
                f"{robots + self.levels + 2}; the int16 state allows robots + levels + 2 <= {np.iinfo(np.int16).max}"
            )
        if len(self.nests) == 0:
            raise ValueError("Scenario.nests must hold the nests of at least one group, got none")
        object.__setattr__(self, "starts", tuple(self._cell(f"starts[{j}]", c) for j, c in enumerate(self.starts)))
        nests = []
        for g, group in enumerate(self.nests):
            group = _as_tuple(f"nests[{g}]", group)
            if len(group) != len(self.starts):
                raise ValueError(
                    f"Scenario.nests[{g}] must hold one nest per formation slot ({len(self.starts)}), got {len(group)}"
                )
            nests.append(tuple(self._cell(f"nests[{g}][{j}]", c) for j, c in enumerate(group)))
        object.__setattr__(self, "nests", tuple(nests))
        self._check_group_starts()
        for i, shape in enumerate(self.obstacles):
            if not isinstance(shape, (Rect, Ellipse)):
                raise ValueError(f"Scenario.obstacles[{i}] must be a Rect or an Ellipse, got {type(shape).__name__}")
        object.__setattr__(
            self,
            "obstacle_cells",
            tuple(self._cell(f"obstacle_cells[{i}]", c) for i, c in enumerate(self.obstacle_cells)),
        )
        footprint = 0
        for i, mover in enumerate(self.moving_obstacles):
            if not isinstance(mover, MovingObstacle):
                raise ValueError(f"Scenario.moving_obstacles[{i}] must be a MovingObstacle, got {type(mover).__name__}")
            footprint += mover.track_length() * shape_cells(mover.shape)
            if footprint > MAX_MOVER_CELLS:
                raise ValueError(
                    f"Scenario.moving_obstacles[{i}]: the moving obstacles' tracks x shape cells come to "
                    f"{footprint:,} cell positions, more than {MAX_MOVER_CELLS:,} (shorter tracks or smaller shapes)"
                )
        self._check_layout()

    def _cell(self, name: str, cell: Any) -> Cell:
        if (
            not isinstance(cell, (tuple, list))
            or len(cell) != 2
            or not all(isinstance(v, (int, np.integer)) and not isinstance(v, bool) for v in cell)
        ):
            raise ValueError(f"Scenario.{name} must be a (row, col) pair of integers, got {cell!r}")
        r, c = int(cell[0]), int(cell[1])
        if not (0 <= r < self.height and 0 <= c < self.width):
            raise ValueError(
                f"Scenario.{name}={(r, c)} lies off the {self.height} x {self.width} grid "
                f"(rows 0..{self.height - 1}, cols 0..{self.width - 1})"
            )
        return (r, c)

    def _check_group_starts(self) -> None:
        """``group_starts``: empty, or one tuple of ``group_size`` cells per group, the first
        being ``starts``."""
        if not self.group_starts:
            return
        if len(self.group_starts) != self.n_groups:
            raise ValueError(
                f"Scenario.group_starts must hold the start cells of every group ({self.n_groups}, one per "
                f"entry of nests) or be empty (every group starts from starts), got {len(self.group_starts)}"
            )
        groups = []
        for g, group in enumerate(self.group_starts):
            group = _as_tuple(f"group_starts[{g}]", group)
            if len(group) != self.group_size:
                raise ValueError(
                    f"Scenario.group_starts[{g}] must hold one start per formation slot ({self.group_size}), "
                    f"got {len(group)}"
                )
            groups.append(tuple(self._cell(f"group_starts[{g}][{j}]", c) for j, c in enumerate(group)))
        if groups[0] != self.starts:
            raise ValueError(
                f"Scenario.group_starts[0]={groups[0]} must be Scenario.starts={self.starts} (group 0's start cells)"
            )
        object.__setattr__(self, "group_starts", tuple(groups))

    def _check_layout(self) -> None:
        starts = [  # shared starts are checked once
            (g, self._start_label(g, j), c)
            for g, grp in enumerate(self.group_starts or (self.starts,))
            for j, c in enumerate(grp)
        ]
        seen: dict[Cell, tuple[int, str]] = {}
        for g, label, cell in starts:  # a start may be shared by groups, not by two slots of one group
            if cell in seen and seen[cell][0] == g:
                raise ValueError(
                    f"Scenario.{label}={cell} is the same cell as Scenario.{seen[cell][1]}; "
                    "the start cells of a group must all differ"
                )
            seen.setdefault(cell, (g, label))
        nests = [(f"nests[{g}][{j}]", c) for g, grp in enumerate(self.nests) for j, c in enumerate(grp)]
        for label, cell in nests:
            if cell in seen:
                raise ValueError(
                    f"Scenario.{label}={cell} is the same cell as Scenario.{seen[cell][1]}; "
                    "starts and nests must all differ"
                )
            seen[cell] = (-1, label)
        labelled = [(label, cell) for _, label, cell in starts] + nests
        static = self.static_mask
        for label, cell in labelled:
            if static[cell]:
                raise ValueError(f"Scenario.{label}={cell} lies on a static obstacle")
        for i in range(len(self.moving_obstacles)):
            covered = self.swept(i)
            for label, cell in labelled:
                if covered[cell]:
                    raise ValueError(
                        f"Scenario.moving_obstacles[{i}] covers Scenario.{label}={cell} at some point of "
                        "its track; moving obstacles must keep clear of start and nest cells"
                    )
        self.check_reachable()
        last_release = (self.n_groups - 1) * self.release_interval
        if last_release >= self.max_steps:
            raise ValueError(
                f"Scenario.release_interval={self.release_interval} releases the last of "
                f"{self.n_groups} groups at step {last_release}, not before "
                f"Scenario.max_steps={self.max_steps}; allowed: (n_groups - 1) * release_interval < max_steps"
            )

    # ------------------------------------------------------------------ derived data
    @property
    def n_groups(self) -> int:
        return len(self.nests)

    @property
    def group_size(self) -> int:
        return len(self.starts)

    @property
    def n_robots(self) -> int:
        return self.n_groups * self.group_size

    @cached_property
    def static_mask(self) -> npt.NDArray[np.bool_]:
        """``(H, W)`` static obstacle cells."""
        mask = np.zeros((self.height, self.width), dtype=bool)
        for shape in self.obstacles:
            mask |= shape.mask(self.height, self.width)
        for cell in self.obstacle_cells:
            mask[cell] = True
        mask.setflags(write=False)
        return mask

    @cached_property
    def moving_tracks(self) -> tuple[tuple[npt.NDArray[np.int64], npt.NDArray[np.int64]], ...]:
        """Per moving obstacle: track offsets ``(T, 2)`` and the ``(row, col)`` cells it covers
        at each position, ``(T, F, 2)`` (see :func:`~cellular_ants_env.core.geometry.moving_cells`)."""
        out = []
        for i, mover in enumerate(self.moving_obstacles):
            try:
                out.append(moving_cells(mover, self.height, self.width))
            except ValueError as err:
                raise ValueError(f"Scenario.moving_obstacles[{i}]: {err}") from None
        return tuple(out)

    def swept(self, i: int | None = None) -> npt.NDArray[np.bool_]:
        """``(H, W)`` cells moving obstacle ``i`` (every one, for None) covers at some point."""
        mask = np.zeros((self.height, self.width), dtype=bool)
        tracks = self.moving_tracks if i is None else self.moving_tracks[i : i + 1]
        for _, cells in tracks:
            mask[cells[..., 0].reshape(-1), cells[..., 1].reshape(-1)] = True
        return mask

    @property
    def start_cells(self) -> tuple[tuple[Cell, ...], ...]:
        """``start_cells[g][j]``: the start cell of slot ``j`` of group ``g`` (``group_starts``,
        or ``starts`` for every group)."""
        return self.group_starts or (self.starts,) * self.n_groups

    @cached_property
    def robot_starts(self) -> npt.NDArray[np.int64]:
        """``(n_robots, 2)`` start cell of each robot (``start_cells`` group after group)."""
        out = np.array([c for grp in self.start_cells for c in grp], dtype=np.int64).reshape(-1, 2)
        out.setflags(write=False)
        return out

    @cached_property
    def formation_axes(self) -> npt.NDArray[np.int64]:
        """``(n_groups, 2)``: each group's formation axis, the unit step along the dominant
        axis from its slot 0's start to its last slot's, along the columns on a tie (east for a
        row numbered west to east; ``(0, 0)`` for a group of one robot: its slots never cross)."""
        out = np.zeros((self.n_groups, 2), dtype=np.int64)
        for g, grp in enumerate(self.start_cells):
            d_row, d_col = grp[-1][0] - grp[0][0], grp[-1][1] - grp[0][1]
            out[g] = (0, int(np.sign(d_col))) if abs(d_col) >= abs(d_row) else (int(np.sign(d_row)), 0)
        out.setflags(write=False)
        return out

    @cached_property
    def robot_nests(self) -> npt.NDArray[np.int64]:
        """``(n_robots, 2)`` initial nest of each robot."""
        out = np.array([c for grp in self.nests for c in grp], dtype=np.int64).reshape(-1, 2)
        out.setflags(write=False)
        return out

    @cached_property
    def release_steps(self) -> npt.NDArray[np.int64]:
        """``(n_robots,)`` step at which each robot is released."""
        out = np.repeat(np.arange(self.n_groups, dtype=np.int64) * self.release_interval, self.group_size)
        out.setflags(write=False)
        return out

    @property
    def geodesic_affordable(self) -> bool:
        """Whether per-nest geodesic fields fit the budget (``n_robots * H * W`` cells at most
        ``GEODESIC_CELL_BUDGET``); larger scenarios fall back to Chebyshev distances."""
        return self.n_robots * self.height * self.width <= GEODESIC_CELL_BUDGET

    @cached_property
    def nest_distances(self) -> npt.NDArray[np.int32]:
        """``(n_robots, H, W)``: geodesic steps to nest ``i`` (the initial nest of robot i)."""
        out = distance_fields(~self.static_mask, self.robot_nests)
        out.setflags(write=False)
        return out

    @cached_property
    def nest_distances_without_corners(self) -> npt.NDArray[np.int32]:
        """``nest_distances`` when a diagonal move may not pass between two obstacle cells
        (the env's ``corner_cutting=False``)."""
        out = distance_fields(~self.static_mask, self.robot_nests, corner_cutting=False)
        out.setflags(write=False)
        return out

    def check_reachable(self, corner_cutting: bool = True) -> None:
        """``ValueError`` naming the first robot whose nest cannot be reached from its start
        around the static obstacles (``corner_cutting=False``: without squeezing diagonally
        between two obstacle cells)."""
        labels = component_labels(~self.static_mask, corner_cutting=corner_cutting)
        starts, nests = self.robot_starts, self.robot_nests
        for i in range(self.n_robots):
            if labels[starts[i, 0], starts[i, 1]] != labels[nests[i, 0], nests[i, 1]]:
                g, j = divmod(i, self.group_size)
                how = "" if corner_cutting else " without squeezing between obstacle cells (corner_cutting=False)"
                raise ValueError(
                    f"Scenario.nests[{g}][{j}]={self.nests[g][j]} cannot be reached from "
                    f"Scenario.{self._start_label(g, j)}={self.start_cells[g][j]} around the static obstacles{how}"
                )

    def _start_label(self, g: int, j: int) -> str:
        return f"group_starts[{g}][{j}]" if self.group_starts else f"starts[{j}]"

    @cached_property
    def makespan_lower_bound(self) -> int:
        """Steps until the last robot could arrive on its *initial* nest with nothing but static
        walls in its way: max over robots of release step + geodesic steps from start to nest
        (Chebyshev steps when ``geodesic_affordable`` is False). Not a bound when slots swap (a
        swap gives a robot a nearer nest): see :attr:`group_makespan_bounds`. Kept as the
        reference of protocols 1-3 and of the families' step limits."""
        starts, nests = self.robot_starts, self.robot_nests
        if self.geodesic_affordable:
            idx = np.arange(self.n_robots)
            dist = self.nest_distances[idx, starts[:, 0], starts[:, 1]].astype(np.int64)
        else:
            dist = np.abs(nests - starts).max(axis=1)
        return int(np.max(self.release_steps + dist))

    @cached_property
    def start_nest_steps(self) -> npt.NDArray[np.int64]:
        """``(n_groups, S, S)``: steps from slot ``j``'s start to nest ``k`` of the same group,
        around the static obstacles with corner cutting (Chebyshev steps when
        ``geodesic_affordable`` is False): no robot can do better, whatever the env's settings."""
        s = self.group_size
        out = np.empty((self.n_groups, s, s), dtype=np.int64)
        for g in range(self.n_groups):
            starts = self.robot_starts[g * s : (g + 1) * s]
            nests = self.robot_nests[g * s : (g + 1) * s]
            if self.geodesic_affordable:
                fields = self.nest_distances[g * s : (g + 1) * s]  # (S nests, H, W)
                out[g] = fields[:, starts[:, 0], starts[:, 1]].T
            else:
                out[g] = np.abs(starts[:, None, :] - nests[None, :, :]).max(axis=2)
        out.setflags(write=False)
        return out

    @cached_property
    def group_makespan_bounds(self) -> tuple[int, ...]:
        """Per subgroup, a lower bound on the step its last robot arrives: its release step plus
        the bottleneck assignment of its robots to its nests (the smallest, over the ways to
        give every robot a nest of the group, of the largest start-to-nest distance). A slot
        swap exchanges two robots' nests within a group, so whatever the swaps, the group ends
        on some such assignment, each robot at least its distance away; a robot moves at most
        one cell a step and enters the grid at its release step at the earliest."""
        release = self.release_interval
        return tuple(g * release + bottleneck_assignment(self.start_nest_steps[g]) for g in range(self.n_groups))

    @property
    def makespan_bound(self) -> int:
        """A lower bound on the makespan that holds whatever slots swap: the largest of
        :attr:`group_makespan_bounds`."""
        return max(self.group_makespan_bounds)

    # ------------------------------------------------------------------ ASCII maps
    @classmethod
    def from_ascii(
        cls,
        text: str,
        *,
        n_groups: int | None = None,
        release_interval: int = PAPER_PARAMS["release_interval"],
        name: str = "ascii",
        **params: Any,
    ) -> Scenario:
        """Build a scenario from a map: ``.`` free, ``#`` obstacle, ``S`` start, ``N`` nest,
        and for groups with cells of their own ``a``-``i`` a start and ``A``-``I`` a nest of
        group 0-8.

        Start and nest cells are matched to formation slots from left to right (by column,
        then row), within each group. Starts: the ``S`` cells are every group's, or each group
        has its lettered start cells (``a`` group 0, ``b`` group 1, ...: groups that enter from
        different sides). Nests: each group has its lettered nest cells (``A``, ``B``, ...), or
        group 0's nests are the ``N`` cells and group ``g``'s lie ``g`` cells behind them,
        toward the starts along the main direction of travel, so that robots that arrived (and
        stay on their nests) never block a later group. ``n_groups`` defaults to the groups the
        letters name, else 2 (an ``S``/``N`` map); a map that names its groups must agree with
        it. Other keyword parameters (``levels``, ``evaporation_period``, ``max_steps``,
        ``moving_obstacles``, ``description``) are passed to the constructor.
        """
        rows = _map_rows(text)
        height, width = len(rows), len(rows[0])
        try:
            data = "".join(rows).encode("ascii")
        except UnicodeEncodeError as err:
            r, c = divmod(err.start, width)
            raise ValueError(_bad_char(rows[r][c], r, c)) from None
        grid = np.frombuffer(data, dtype=np.uint8).reshape(height, width)  # linear in the map's size
        bad = np.argwhere(~_ASCII_ALLOWED[grid])
        if len(bad):
            r, c = (int(v) for v in bad[0])
            raise ValueError(_bad_char(rows[r][c], r, c))
        present = {chr(v) for v in np.unique(grid).tolist()}
        by_slot = lambda cell: (cell[1], cell[0])  # noqa: E731  (left to right)
        cells: dict[str, list[Cell]] = {
            ch: sorted(((int(r), int(c)) for r, c in np.argwhere(grid == ord(ch)).tolist()), key=by_slot)
            for ch in present - set(".")
        }
        n_groups = _ascii_groups(present, n_groups)
        size = len(cells.get("S", cells.get("a", [])))
        group_starts = [cells.get(GROUP_START_CHARS[g], []) for g in range(n_groups)] if "a" in present else []
        lettered_nests = [cells.get(GROUP_NEST_CHARS[g], []) for g in range(n_groups)] if "A" in present else []
        lettered = (("start", GROUP_START_CHARS, group_starts), ("nest", GROUP_NEST_CHARS, lettered_nests))
        for label, chars, groups in lettered:
            for g, group in enumerate(groups):
                if len(group) != size or not size:
                    raise ValueError(
                        f"from_ascii: group {g} has {len(group)} {label} cell(s) ({chars[g]!r}), group 0 has {size} "
                        f"start cell(s); every group needs one start and one nest per formation slot (at least one)"
                    )
        starts = group_starts[0] if group_starts else cells.get("S", [])
        if lettered_nests:
            nests = [tuple(group) for group in lettered_nests]
        else:
            every_start = cells.get("S", []) + [cell for group in group_starts for cell in group]
            nests = _nests_behind(rows, starts, cells.get("N", []), n_groups, every_start)
        return cls(
            name=name,
            height=height,
            width=width,
            starts=tuple(starts),
            nests=tuple(nests),
            obstacle_cells=tuple(cells.get("#", [])),
            release_interval=release_interval,
            group_starts=tuple(tuple(group) for group in group_starts) if len(group_starts) > 1 else (),
            **params,
        )

    def to_ascii(self) -> str:
        """The static map as text: ``#`` obstacle, ``S`` start, ``N`` nest of group 0,
        ``n`` nest of a later group, ``.`` free. A scenario with ``group_starts`` is written in
        ``from_ascii``'s lettered form (``a``/``A`` group 0's starts and nests, ``b``/``B``
        group 1's, ...), which reads back to the same cells. Moving obstacles are not drawn."""
        grid = np.where(self.static_mask, "#", ".").astype("<U1")
        lettered = bool(self.group_starts) and self.n_groups <= len(GROUP_START_CHARS)
        for g, group in enumerate(self.start_cells):
            for r, c in group:
                grid[r, c] = GROUP_START_CHARS[g] if lettered else "S"
        for g, group in enumerate(self.nests):
            for r, c in group:
                grid[r, c] = GROUP_NEST_CHARS[g] if lettered else ("N" if g == 0 else "n")
        return "\n".join("".join(row) for row in grid)


#: ``_ASCII_ALLOWED[byte]``: the byte is a map character of ``ASCII_CHARS``.
_ASCII_ALLOWED = np.zeros(256, dtype=bool)
_ASCII_ALLOWED[[ord(ch) for ch in (*ASCII_CHARS, *GROUP_START_CHARS, *GROUP_NEST_CHARS)]] = True


def _ascii_groups(present: set[str], n_groups: int | None) -> int:
    """The number of groups of an ASCII map: the letters it uses (consecutive from ``a``/``A``,
    not beside ``S``/``N`` of the same kind), else ``n_groups`` (2 if None)."""
    named = 0
    for label, chars, plain in (("start", GROUP_START_CHARS, "S"), ("nest", GROUP_NEST_CHARS, "N")):
        used = [ch in present for ch in chars]
        if not any(used):
            continue
        if plain in present:
            raise ValueError(
                f"from_ascii: the map marks {label}s both with {plain!r} and with group letters "
                f"({chars[0]!r}-{chars[-1]!r}); use one or the other"
            )
        count = used.index(False) if False in used else len(used)
        if any(used[count:]):
            raise ValueError(
                f"from_ascii: the map's {label} letters skip group {count} ({chars[count]!r}); groups are "
                f"lettered {chars[0]!r}, {chars[1]!r}, ... without gaps"
            )
        if named and count != named:
            raise ValueError(f"from_ascii: the map's start letters name {named} groups, its nest letters {count}")
        named = count
    if named:
        if n_groups is not None and n_groups != named:
            raise ValueError(f"from_ascii: n_groups={n_groups}, but the map's letters name {named} groups")
        return named
    if n_groups is None:
        return 2
    check_int("n_groups", n_groups, minimum=1)
    return n_groups


def _nests_behind(
    rows: list[str], starts: list[Cell], nests0: list[Cell], n_groups: int, start_cells: list[Cell]
) -> list[tuple[Cell, ...]]:
    """Group ``g``'s nests ``g`` cells behind the ``N`` cells, toward the starts."""
    if len(starts) != len(nests0) or not starts:
        marks = "'S'" if start_cells == starts else "start cells of each group"
        raise ValueError(
            f"from_ascii: the map must hold as many {marks} as 'N' cells (one per formation slot, at least "
            f"one); got {len(starts)} {marks} and {len(nests0)} 'N'"
        )
    back = _backward_step(start_cells, nests0)
    height, width = len(rows), len(rows[0])
    nests: list[tuple[Cell, ...]] = []
    for g in range(n_groups):
        group = tuple((r + g * back[0], c + g * back[1]) for r, c in nests0)
        for j, (r, c) in enumerate(group):
            if not (0 <= r < height and 0 <= c < width) or (rows[r][c] != "." and (g or rows[r][c] != "N")):
                raise ValueError(
                    f"from_ascii: group {g}'s nest for slot {j} goes {g} cell(s) behind the 'N' cell "
                    f"{nests0[j]}, at {(r, c)}, which is off the grid or not a free cell; "
                    f"leave free cells behind the nests or use n_groups < {g + 1}"
                )
        nests.append(group)
    return nests


def _bad_char(ch: str, r: int, c: int) -> str:
    allowed = ", ".join(f"{k!r} ({v})" for k, v in ASCII_CHARS.items())
    return f"from_ascii: character {ch!r} at row {r}, col {c}; allowed: {allowed}"


def _map_rows(text: str) -> list[str]:
    """The rows of an ASCII map: blank lines before and after it and an indentation shared by
    every row are dropped; a blank line inside it, a row indented unlike the others, or rows of
    unequal length are errors naming the line."""
    if not isinstance(text, str):
        raise ValueError(f"from_ascii: text must be a str, got {type(text).__name__}")
    lines = textwrap.dedent(text).split("\n")
    filled = [i for i, line in enumerate(lines) if line.strip()]
    if not filled:
        raise ValueError("from_ascii: text holds no map rows")
    rows = []
    for i in range(filled[0], filled[-1] + 1):
        row = lines[i].rstrip()
        if not row:
            raise ValueError(f"from_ascii: line {i + 1} is blank inside the map; a map's rows must follow each other")
        if row[0].isspace():
            raise ValueError(
                f"from_ascii: line {i + 1} starts with white space the other rows do not have (its cells would "
                "shift); indent every row alike, or none"
            )
        rows.append(row)
    for r, row in enumerate(rows):
        if len(row) != len(rows[0]):
            raise ValueError(
                f"from_ascii: row {r} has {len(row)} characters, row 0 has {len(rows[0])}; all rows must be as long"
            )
    return rows


def _backward_step(starts: list[Cell], nests: list[Cell]) -> Cell:
    """Unit step from the nests' centroid toward the starts' centroid along its main axis."""
    d_row = float(np.mean([s[0] for s in starts]) - np.mean([n[0] for n in nests]))
    d_col = float(np.mean([s[1] for s in starts]) - np.mean([n[1] for n in nests]))
    if abs(d_row) >= abs(d_col):
        return (int(math.copysign(1, d_row)) if d_row else -1, 0)
    return (0, int(math.copysign(1, d_col)))


def _as_tuple(name: str, value: Any) -> tuple[Any, ...]:
    if isinstance(value, (str, bytes)) or not hasattr(value, "__iter__"):
        raise ValueError(f"Scenario.{name} must be a sequence, got {value!r}")
    return tuple(value)
