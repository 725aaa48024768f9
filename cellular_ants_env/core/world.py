"""The batched CA world: state arrays with a leading batch dimension and the step update.

``B`` environments of the same size (``H x W``, ``N`` robots, same levels and evaporation)
are stepped together; a single environment is ``B = 1``. Cells are addressed by global flat
indices into padded grids (see :mod:`cellular_ants_env.core.kernels`); robots by
``(b, i)`` or by the global robot index ``b * N + i``. Nothing here touches every cell on a
step: the cost of a step grows with the number of robots (and of moving-obstacle cells), not
with the grid's area.

Order of one step, all from the state at the start of the step:

1. robots move (:func:`~cellular_ants_env.core.kernels.resolve_moves`);
2. every cell a robot left is marked with the top pheromone level;
3. robots standing on their nest arrive (and stay there as occupied cells);
4. formation neighbours that crossed each other swap slots and nests (see ``_swap_crossed``);
5. moving obstacles that are due advance one cell unless that would cover a robot;
6. waiting robots whose release step has come enter their start cell if it is free.

:meth:`World.step` is that step for robots that move one Moore cell at a time (the grid). A
backend that decides the moves itself (the physics: bodies end up wherever they were
stopped) calls the same parts in the same order through the public step API:
:meth:`~World.begin_step`, :meth:`~World.move_robots`, :meth:`~World.mark_trail`,
:meth:`~World.plan_movers` / :meth:`~World.apply_movers` and :meth:`~World.release`.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Final

import numpy as np
import numpy.typing as npt

from cellular_ants_env.core.kernels import NO_CLAIM, first_claims, move_offsets, pheromone_table, resolve_moves
from cellular_ants_env.core.scenario import Scenario
from cellular_ants_env.layout import STATE_PLANES, StateLayout
from cellular_ants_env.types import ACTIVE, ARRIVED, MOVE_LENGTHS, MOVES, WAITING, paper_cell_codes

#: ``deposit`` of a cell that was never marked.
NEVER: Final[int] = -(2**30)
#: Bits of ``World.code``, one byte per cell.
WALL: Final[int] = 1  # static obstacle or the frame
MOVER: Final[int] = 2  # a moving obstacle covers the cell
ROBOT: Final[int] = 4  # a robot stands on the cell
NEST: Final[int] = 8  # the cell is a nest
FRAME: Final[int] = 16  # the cell is the grid's frame (its edge: also WALL), the CA's fixed boundary state
CLOSED: Final[int] = WALL | MOVER | ROBOT  # a robot cannot move in
NO_ROBOTS: Final = np.zeros(0, dtype=np.int64)
#: Rows of ``World.ints``, each a ``(B, N)`` attribute of the same name.
ROBOT_INTS: Final = ("position", "nest", "start", "nest_id", "release_step", "slot", "group", "heading", "arrival_step")
#: Planes of ``World.coords``.
ROBOT_RC, NEST_RC, START_RC = 0, 1, 2
#: Scenario fields that size a world's arrays (and an env's spaces): every scenario a world is
#: reset to has the world's values. The environments of one batch also share
#: ``evaporation_period`` (one pheromone table), which may change from one reset to the next.
SHAPE_FIELDS: Final = ("height", "width", "n_robots", "group_size", "levels")

IntArr = npt.NDArray[np.int64]
BoolArr = npt.NDArray[np.bool_]


def check_compatible(scenarios: list[Scenario], want: dict[str, int], *shared: str, against: str = "this env") -> None:
    """Raise ``ValueError`` unless every scenario has the values ``want`` (field -> value, those
    of ``against``) and all of them agree on the fields ``shared``; the message names the
    field, both values and the scenario."""
    for s in _distinct(scenarios):
        for name, value in want.items():
            if getattr(s, name) != value:
                raise ValueError(
                    f"scenario {s.name!r} has {name}={getattr(s, name)!r} but {against} has {name}={value!r}: "
                    f"{', '.join(SHAPE_FIELDS)} are fixed for an env (and evaporation_period for a batch); "
                    "make a new env for another size"
                )
    for name in shared:
        values = {getattr(s, name) for s in _distinct(scenarios)}
        if len(values) > 1:
            raise ValueError(f"every scenario of a batch must have the same {name}; got {sorted(values)}")


def _distinct(scenarios: list[Scenario]) -> list[Scenario]:
    """The distinct scenario objects of ``scenarios`` (a batch often repeats one), first-seen order."""
    return list({id(s): s for s in scenarios}.values())


def _stack(scenarios: list[Scenario], value: Any) -> npt.NDArray[Any]:
    """``np.stack([value(s) for s in scenarios])``, with ``value`` taken once per distinct scenario."""
    rows: dict[int, int] = {}
    index = [rows.setdefault(id(s), len(rows)) for s in scenarios]
    stacked = np.stack([value(s) for s in _distinct(scenarios)])
    return stacked if len(rows) == len(index) else stacked[index]


@dataclass
class StepOutcome:
    """What one step did, per robot ``(B, N)``."""

    moved: IntArr  # (K,) global robot indices b * N + i of the robots that moved
    moved_length: npt.NDArray[np.float64]  # (K,) distance each of them travelled, in cells (1 or sqrt 2 on the grid)
    collided: BoolArr  # (B, N)
    arrived_now: BoolArr  # (B, N)
    swapped: IntArr  # (S,) global robot indices that exchanged slots this step


class MovingSet:
    """Moving obstacles of the batch, padded to ``M`` obstacles, ``T`` track positions and
    ``F`` cells per footprint. Padding cells point at flat index 0 of each grid (a corner of
    the obstacle frame, an obstacle anyway), so they never block or free anything.

    Attributes:
        frames: ``(B, M, T, F)`` global flat cell indices of each footprint.
        block: ``(4, B, M)`` the integers below, in one array (compiled kernels take it whole).
        track_len: ``(B, M)``, 0 for padding obstacles; period: ``(B, M)``; phase: ``(B, M)``
            current track position; wait: ``(B, M)`` steps since the last move (views of ``block``).
    """

    def __init__(self, frames: IntArr, block: IntArr) -> None:
        self.frames = frames
        self.block = block
        self.track_len, self.period, self.phase, self.wait = block


class World:
    """State of ``B`` environments and the CA update. Integer indices only.

    Attributes (``B`` environments, ``N`` robots each, ``C = B * Hp * Wp`` cells):
        code: ``(C,)`` uint8 bit set per cell (``WALL``, ``MOVER``, ``ROBOT``, ``NEST``, ``FRAME``).
        deposit: ``(C,)`` int32 step of the last pheromone deposit (``NEVER``).
        t: ``(B,)`` steps done.
        position, nest, start: ``(B, N)`` global flat cells of each robot, its current nest
            and its slot's start (a waiting robot's position is its start).
        coords: ``(3, B, N, 2)`` unpadded ``(row, col)`` of each robot (``robot_rc``, a waiting
            robot's is its start), its nest (``nest_rc``) and its slot's start (``start_rc``),
            stacked in that order (``ROBOT_RC``, ``NEST_RC``, ``START_RC``) so one gather
            reads them all; the three names are views of it.
        status: ``(B, N)`` ``WAITING``, ``ACTIVE`` or ``ARRIVED``.
        heading: ``(B, N)`` last action that moved the robot (0 before any).
        group, slot, nest_id: ``(B, N)``; ``nest_id`` names the nest (robot i's initial one).
        neighbour: ``(B, N, 2)`` robot index of the left and right formation neighbour, -1.
        events: count of status and slot changes (observers refresh cached fields on it).
    """

    position: IntArr
    nest: IntArr
    start: IntArr
    nest_id: IntArr
    release_step: IntArr
    slot: IntArr
    group: IntArr
    heading: IntArr
    arrival_step: IntArr
    t: IntArr
    n_arrived: IntArr
    swap_count: IntArr

    def __init__(
        self, scenarios: list[Scenario], geodesic: bool = True, slot_swaps: bool = True, corner_cutting: bool = True
    ) -> None:
        if not scenarios:
            raise ValueError("World needs at least one scenario")
        first = scenarios[0]
        fields = (*SHAPE_FIELDS, "evaporation_period")
        check_compatible(
            scenarios, {f: getattr(first, f) for f in fields}, against=f"the batch's first scenario {first.name!r}"
        )
        self.batch = len(scenarios)
        self.height, self.width = first.height, first.width
        self.padded_height, self.padded_width = first.height + 2, first.width + 2
        self.cells_per_grid = self.padded_height * self.padded_width
        self.n_robots = first.n_robots
        self.group_size = first.group_size
        self.levels = first.levels
        self.moves = move_offsets(self.padded_width)
        self.grid_base = np.arange(self.batch, dtype=np.int64) * self.cells_per_grid  # (B,)
        self.events = 0  # status changes (release, arrival) and resets
        self.link_events = 0  # slot swaps
        self.swapped = NO_ROBOTS  # global indices of the robots of the latest swap
        self.geodesic = geodesic
        self.slot_swaps = slot_swaps
        #: a diagonal move may pass between two obstacle cells (False: it is refused, as for a body)
        self.corner_cutting = corner_cutting
        # per action: flat offsets of the two cells a diagonal move passes between (0 otherwise)
        sides = np.zeros((9, 2, 2), dtype=np.int64)
        sides[:, 0, 0], sides[:, 1, 1] = MOVES[:, 0], MOVES[:, 1]
        self.beside = sides @ np.array([self.padded_width, 1], dtype=np.int64)  # (9, 2)
        self._diagonal = (MOVES[:, 0] != 0) & (MOVES[:, 1] != 0)
        #: the (read-only) "nobody arrived" mask a step returns when nobody arrived
        self.no_arrival = np.zeros((self.batch, self.n_robots), dtype=bool)
        self.no_arrival.setflags(write=False)
        self.reset(scenarios)

    # ------------------------------------------------------------------ reset
    def reset(self, scenarios: list[Scenario]) -> None:
        """Lay out ``scenarios`` (one per batch entry) at step 0."""
        if len(scenarios) != self.batch:
            raise ValueError(f"World.reset needs {self.batch} scenarios, got {len(scenarios)}")
        check_compatible(scenarios, self.shape(), "evaporation_period")
        if not self.corner_cutting:
            for s in _distinct(scenarios):
                s.check_reachable(corner_cutting=False)
        self.scenarios = list(scenarios)
        self.period = scenarios[0].evaporation_period
        self.pheromone_lut = pheromone_table(self.levels, self.period)
        b, n = self.batch, self.n_robots
        wall = np.ones((b, self.padded_height, self.padded_width), dtype=bool)
        wall[:, 1:-1, 1:-1] = _stack(scenarios, lambda s: s.static_mask)
        frame = np.ones((self.padded_height, self.padded_width), dtype=bool)
        frame[1:-1, 1:-1] = False
        self.code = np.where(wall, np.uint8(WALL), np.uint8(0))  # uint8 throughout: no int64 map in between
        self.code[:, frame] |= FRAME
        self.code = self.code.reshape(-1)
        self.deposit = np.full(b * self.cells_per_grid, NEVER, dtype=np.int32)
        self.claims = np.full(b * self.cells_per_grid, NO_CLAIM, dtype=np.int64)  # scratch of resolve_moves
        # per-env integers in one block (compiled kernels take it whole): t, n_arrived, swap_count
        self.per_env = np.zeros((3, b), dtype=np.int64)
        self.t, self.n_arrived, self.swap_count = self.per_env
        # per-robot integers in one block, ROBOT_INTS order; the names are views of it
        self.ints = np.zeros((len(ROBOT_INTS), b, n), dtype=np.int64)
        (
            self.position, self.nest, self.start, self.nest_id, self.release_step,
            self.slot, self.group, self.heading, self.arrival_step,
        ) = self.ints  # fmt: skip

        base = self.grid_base[:, None]
        self.coords = np.zeros((3, b, n, 2), dtype=np.int64)
        self.robot_rc, self.nest_rc, self.start_rc = self.coords[ROBOT_RC], self.coords[NEST_RC], self.coords[START_RC]
        self.nest_rc[...] = _stack(scenarios, lambda s: s.robot_nests)
        self.start_rc[...] = _stack(scenarios, lambda s: s.robot_starts)
        self.robot_rc[...] = self.start_rc
        self.nest[...] = self.to_flat(self.nest_rc) + base
        self.start[...] = self.to_flat(self.start_rc) + base
        self.code[self.nest.reshape(-1)] |= NEST
        self.nest_id[...] = np.arange(n, dtype=np.int64)
        self.release_step[...] = _stack(scenarios, lambda s: s.release_steps)
        self.slot[...] = np.arange(n, dtype=np.int64) % self.group_size
        self.group[...] = np.arange(n, dtype=np.int64) // self.group_size
        self._link_neighbours()
        if self.geodesic:
            # geodesic steps to each nest id over padded flat cells, flattened: (B * N * Hp * Wp,)
            dist = np.zeros((b, n, self.padded_height, self.padded_width), dtype=np.float32)  # frame: never read
            field = "nest_distances" if self.corner_cutting else "nest_distances_without_corners"
            dist[:, :, 1:-1, 1:-1] = _stack(scenarios, lambda s: getattr(s, field))
            self.nest_distance = dist.reshape(-1)

        self.position[...] = self.start
        self.status = np.full((b, n), WAITING, dtype=np.int8)
        self.arrival_step[...] = -1
        # (B, N, 2) each robot's formation axis: its group's (Scenario.formation_axes)
        self.axis = _stack(scenarios, lambda s: np.repeat(s.formation_axes, s.group_size, axis=0))
        self.t_max = 0
        self._cached_events = -1
        self._distance_events = (-1, -1)
        self.movers = self._build_movers(scenarios)
        self._paint_movers()
        self.next_release = 0
        self.release()
        self.events += 1

    def shape(self) -> dict[str, int]:
        """The world's values of ``SHAPE_FIELDS`` (attributes of the same names)."""
        return {name: getattr(self, name) for name in SHAPE_FIELDS}

    def reset_envs(self, envs: list[int], scenarios: list[Scenario]) -> None:
        """Lay out ``scenarios`` in batch entries ``envs`` at step 0; the others go on as they are."""
        if len(envs) != len(scenarios) or not envs:
            raise ValueError(
                f"reset_envs needs one scenario per env, got {len(envs)} envs and {len(scenarios)} scenarios"
            )
        check_compatible(scenarios, {**self.shape(), "evaporation_period": self.period}, against="this batch")
        if len(set(envs)) != len(envs) or min(envs) < 0 or max(envs) >= self.batch:
            raise ValueError(f"reset_envs: envs must be distinct indices in 0..{self.batch - 1}, got {envs}")
        distinct = _distinct(scenarios)  # lay out each distinct map once, copy it to its entries
        fresh = World(distinct, geodesic=self.geodesic, slot_swaps=self.slot_swaps, corner_cutting=self.corner_cutting)
        order = {id(sc): j for j, sc in enumerate(distinct)}
        pick = np.array([order[id(sc)] for sc in scenarios], dtype=np.int64)  # fresh entry of each env
        cells, n, k = self.cells_per_grid, self.n_robots, len(distinct)
        rows = np.asarray(envs, dtype=np.int64)
        for j, b in enumerate(envs):
            self.scenarios[b] = scenarios[j]
        self.code.reshape(self.batch, cells)[rows] = fresh.code.reshape(k, cells)[pick]
        self.deposit.reshape(self.batch, cells)[rows] = fresh.deposit.reshape(k, cells)[pick]
        shift = ((rows - pick) * cells)[:, None]  # the fresh world's global cell indices -> this one's
        self.ints[:, rows] = fresh.ints[:, pick]
        for name in ("nest", "start", "position"):
            getattr(self, name)[rows] += shift
        self.status[rows] = fresh.status[pick]
        self.axis[rows] = fresh.axis[pick]
        self.coords[:, rows] = fresh.coords[:, pick]
        self.per_env[:, rows] = fresh.per_env[:, pick]  # t, n_arrived and swap_count of a new episode
        if self.geodesic:
            distances = fresh.nest_distance.reshape(k, n * cells)
            self.nest_distance.reshape(self.batch, n * cells)[rows] = distances[pick]
        old, kept = self.movers, np.setdiff1d(np.arange(self.batch), envs)
        self.movers = self._build_movers(self.scenarios)  # phase 0 for the new ones
        m = min(old.phase.shape[1], self.movers.phase.shape[1])
        self.movers.phase[kept, :m] = old.phase[kept, :m]
        self.movers.wait[kept, :m] = old.wait[kept, :m]
        self._link_neighbours()
        self.t_max = int(self.t.max())
        self._schedule_release()
        self.events += 1

    def _link_neighbours(self) -> None:
        """``neighbour[b, i] = (left, right)``: robot indices of slot - 1 and slot + 1 of
        robot i's group, -1 where the slot has no neighbour on that side."""
        size = self.group_size
        # robot of every (group, slot) as a flat index b * N + group * S + slot
        slot_robot = np.empty(self.batch * self.n_robots, dtype=np.int64)
        base = np.arange(self.batch)[:, None] * self.n_robots
        slot_robot[(base + self.group * size + self.slot).reshape(-1)] = np.tile(np.arange(self.n_robots), self.batch)
        cell = base + self.group * size + self.slot  # (B, N) this robot's (group, slot) cell
        left = np.where(self.slot > 0, slot_robot[np.maximum(cell - 1, 0)], -1)
        right = np.where(self.slot < size - 1, slot_robot[np.minimum(cell + 1, slot_robot.size - 1)], -1)
        self.neighbour = np.stack([left, right], axis=-1)  # (B, N, 2)

    def to_flat(self, cells: npt.ArrayLike) -> IntArr:
        """Local flat indices (within one padded grid) of unpadded ``(..., 2)`` cells."""
        rc = np.asarray(cells, dtype=np.int64)
        return (rc[..., 0] + 1) * self.padded_width + (rc[..., 1] + 1)

    def _build_movers(self, scenarios: list[Scenario]) -> MovingSet:
        tracks = [s.moving_tracks for s in scenarios]
        n_max = max((len(t) for t in tracks), default=0)
        t_max = max((len(tr) for t in tracks for tr, _ in t), default=1)
        f_max = max((cells.shape[1] for t in tracks for _, cells in t), default=1)
        frames = np.zeros((self.batch, n_max, t_max, f_max), dtype=np.int64)
        track_len = np.zeros((self.batch, n_max), dtype=np.int64)
        period = np.ones((self.batch, n_max), dtype=np.int64)
        for b, (scenario, per_env) in enumerate(zip(scenarios, tracks)):
            frames[b] = self.grid_base[b]
            for m, ((track, cells), spec) in enumerate(zip(per_env, scenario.moving_obstacles)):
                frames[b, m, : len(track), : cells.shape[1]] = self.to_flat(cells) + self.grid_base[b]
                track_len[b, m] = len(track)
                period[b, m] = spec.period
        block = np.zeros((4, self.batch, n_max), dtype=np.int64)
        block[0], block[1] = track_len, period
        return MovingSet(frames, block)

    def _mover_cells(self, phase: IntArr) -> IntArr:
        """``(B, M, F)`` footprint cells of every moving obstacle at ``phase``."""
        b_idx, m_idx = np.indices(phase.shape)
        return self.movers.frames[b_idx, m_idx, phase]

    def _paint_movers(self) -> None:
        self.code[self._mover_cells(self.movers.phase)] |= MOVER

    # ------------------------------------------------------------------ step
    def step(self, actions: IntArr) -> StepOutcome:
        """Advance every environment by one CA step. ``actions`` is ``(B, N)`` in 0..8.

        The stages, in order (the compiled kernel's stages have the same names):
        :meth:`resolve_moves`, :meth:`begin_step`, the moves (``_move``), :meth:`swap_crossed`,
        :meth:`advance_movers`, :meth:`release`."""
        moved, entered, collided = self.resolve_moves(actions)
        headings = actions.reshape(-1)[moved]
        self.begin_step()
        rc = self.robot_rc.reshape(-1, 2)[moved] + np.take(MOVES, headings, axis=0)  # one Moore cell each
        arrived_now, swapped = self.swap_crossed(self._move(moved, entered, rc, headings))
        self.advance_movers()
        self.release()
        return StepOutcome(moved, MOVE_LENGTHS[headings], collided.reshape(actions.shape), arrived_now, swapped)

    def resolve_moves(self, actions: IntArr) -> tuple[IntArr, IntArr, BoolArr]:
        """Which robots move, from the state at the start of the step (``kernels.resolve_moves``):
        the global indices of the robots that move, the cells they enter and the ``(B * N,)``
        collisions (a closed target, a squeeze between obstacles without corner cutting, or a
        cell a robot of lower global index claimed first)."""
        if self.events != self._cached_events:
            self._cache_masks()
        flat_actions = actions.reshape(-1)
        position = self.position.reshape(-1)
        target = position + self.moves[flat_actions]
        moving = self._active_flat & (flat_actions != 0)
        target_open = (self.code[target] & CLOSED) == 0
        if not self.corner_cutting:
            target_open &= ~self.squeezed(position, flat_actions)
        moved, collided = resolve_moves(target, moving, target_open, self.claims)
        return moved, target[moved], collided

    def squeezed(self, cells: IntArr, actions: IntArr) -> BoolArr:
        """The corner-cutting rule on cell codes: whether diagonal move ``actions`` from the
        global flat ``cells`` passes between two cells a body cannot cross (walls or movers)."""
        beside = cells[:, None] + self.beside[actions]  # (K, 2)
        return ((self.code[beside] & (WALL | MOVER)) != 0).all(axis=1) & self._diagonal[actions]

    def after_compiled_step(self, t_max: int, next_release: int, events: int, swapped: IntArr | None) -> None:
        """Bookkeeping after :func:`cellular_ants_env.backends.grid.kernel.grid_step` changed the arrays
        in place: the clock, the release schedule, the event counters and the latest swap."""
        self.t_max = t_max
        self.next_release = next_release
        if events:
            self.events += events
        if swapped is not None:
            self.swapped = swapped
            self.link_events += 1
            self._cached_events = -1  # the numpy path's neighbour pairs changed

    def begin_step(self) -> None:
        """Advance every environment's clock by one step (first of a step's updates)."""
        self.t += 1
        self.t_max += 1

    def move_robots(self, moved: IntArr, entered: IntArr, headings: IntArr) -> tuple[BoolArr, IntArr]:
        """Move robots ``moved`` (global indices) to the free global flat cells ``entered``, any
        distance away; ``headings`` (actions 1..8) are recorded as their last moves.

        The cells left are marked with pheromone, robots on their nests arrive and crossed
        formation neighbours swap. Returns the ``(B, N)`` arrivals and the robots that swapped.
        Call after :meth:`begin_step`.
        """
        local = entered - self.grid_base[moved // self.n_robots]
        rc = np.stack(np.divmod(local, self.padded_width), axis=1) - 1
        return self.swap_crossed(self._move(moved, entered, rc, headings))

    def _move(self, moved: IntArr, entered: IntArr, rc: IntArr, headings: IntArr) -> BoolArr:
        """The moves happen (``(K, 2)`` unpadded cells ``rc`` of ``entered`` known): the cells
        left are marked, robots on their nests arrive; returns the ``(B, N)`` arrivals."""
        code, position = self.code, self.position.reshape(-1)
        arrived_now = self.no_arrival
        if len(moved):
            left = position[moved]
            code[left] -= ROBOT
            code[entered] += ROBOT
            self.deposit[left] = self.t[moved // self.n_robots] if self.batch > 1 else self.t_max
            position[moved] = entered
            self.robot_rc.reshape(-1, 2)[moved] = rc
            self.heading.reshape(-1)[moved] = headings
            reached = entered == self.nest.reshape(-1)[moved]
            if reached.any():
                arrived_now = self._arrive(moved[reached])
        return arrived_now

    def swap_crossed(self, arrived_now: BoolArr) -> tuple[BoolArr, IntArr]:
        """With slot swaps on, crossed formation pairs swap (``_swap_crossed``) on every step,
        whether or not anyone moved (a pair left crossed by a chained pair swaps later), and
        a robot now on its new nest arrives. Returns the arrivals (``arrived_now`` and those)
        and the robots that swapped."""
        if not self.slot_swaps:
            return arrived_now, NO_ROBOTS
        swapped = self._swap_crossed()
        if len(swapped):
            on_nest = self.position.reshape(-1)[swapped] == self.nest.reshape(-1)[swapped]
            if on_nest.any():
                now_arrived = self._arrive(swapped[on_nest])
                arrived_now = now_arrived if arrived_now is self.no_arrival else arrived_now | now_arrived
        return arrived_now, swapped

    def mark_trail(self, cells: IntArr) -> None:
        """Mark the global flat ``cells`` with the top pheromone level now, except the cells a
        robot stands on (e.g. the cells a body's centre crossed during the step)."""
        if len(cells):
            cells = cells[(self.code[cells] & ROBOT) == 0]
            self.deposit[cells] = self.t[cells // self.cells_per_grid]

    def _swap_crossed(self) -> IntArr:
        """Swap the slots (and nests and slot starts) of formation neighbours that crossed.

        Slots are numbered along the formation axis (``axis``, per robot its group's: east for
        a row formation). When a bypass has put a robot strictly beyond its right neighbour
        along the axis, both being on the grid and not arrived, the two exchange slots, nests
        and slot start cells; agent names never change. A robot takes part in at most one swap
        per step. Returns the global indices of the robots that swapped.
        """
        if self.events != self._cached_events:  # a robot arrived this step: it swaps no more
            self._cache_masks()
        pair_left, pair_right = self._pairs  # global indices of active neighbour pairs (left, right)
        if not len(pair_left):
            return NO_ROBOTS
        proj = (self.robot_rc * self.axis).sum(axis=-1).reshape(-1)  # (B * N,)
        crossed = proj[pair_left] > proj[pair_right]
        if not crossed.any():
            return NO_ROBOTS
        lefts, rights = pair_left[crossed], pair_right[crossed]
        taken = set(rights.tolist())  # a robot takes part in one swap: drop chained pairs
        keep = np.array([x not in taken for x in lefts.tolist()], dtype=bool)
        a, c = lefts[keep], rights[keep]
        bb = a // self.n_robots
        for arr in (self.slot, self.nest, self.nest_id, self.start):
            flat = arr.reshape(-1)
            flat[a], flat[c] = flat[c], flat[a].copy()
        for coords in (self.nest_rc, self.start_rc):
            pts = coords.reshape(-1, 2)
            pts[a], pts[c] = pts[c], pts[a].copy()
        self._link_neighbours()
        self.swap_count += np.bincount(bb, minlength=self.batch)
        self.swapped = np.concatenate([a, c])
        self.link_events += 1  # observers update the neighbour-dependent fields only
        self._cache_masks()
        return self.swapped

    def _cache_masks(self) -> None:
        """Event-driven masks used on every step."""
        self._active_flat = (self.status == ACTIVE).reshape(-1)
        right = self.neighbour[..., 1].reshape(-1)
        base = np.repeat(np.arange(self.batch) * self.n_robots, self.n_robots)
        partner = base + np.maximum(right, 0)
        ok = (right >= 0) & self._active_flat & self._active_flat[partner]
        self._pairs = (np.flatnonzero(ok), partner[ok])
        self._cached_events = self.events

    def _arrive(self, robots: IntArr) -> BoolArr:
        """Mark global robot indices ``robots`` as arrived now; returns the ``(B, N)`` mask."""
        arrived_now = np.zeros(self.batch * self.n_robots, dtype=bool)
        arrived_now[robots] = True
        self.status.reshape(-1)[robots] = ARRIVED
        self.arrival_step.reshape(-1)[robots] = self.t[robots // self.n_robots]
        self.n_arrived += np.bincount(robots // self.n_robots, minlength=self.batch)
        self.events += 1
        return arrived_now.reshape(self.batch, self.n_robots)

    def advance_movers(self) -> None:
        """Moving obstacles that are due advance one track position unless that would cover a
        robot's cell (:meth:`plan_movers` then :meth:`apply_movers`)."""
        if self.movers.track_len.size:
            go, nxt = self.plan_movers()
            if go.any():
                self.apply_movers(go, nxt)

    def plan_movers(self, blocked: BoolArr | None = None) -> tuple[BoolArr, IntArr]:
        """Count a step for every moving obstacle and decide which advance: ``(B, M)`` mask
        and next track positions. An obstacle waits while its next footprint would cover a
        robot's cell or a ``blocked`` cell (``(C,)``, e.g. under robot bodies)."""
        ms = self.movers
        ms.wait += 1
        due = (ms.wait >= ms.period) & (ms.track_len > 1)
        nxt = np.where(due, (ms.phase + 1) % np.maximum(ms.track_len, 1), ms.phase)
        if not due.any():
            return due, nxt
        cells = self._mover_cells(nxt)
        clear = (self.code[cells] & ROBOT == 0).all(axis=-1)  # (B, M)
        if blocked is not None:
            clear &= ~blocked[cells].any(axis=-1)
        return due & clear, nxt

    def apply_movers(self, go: BoolArr, nxt: IntArr) -> None:
        """Move the obstacles ``go`` to track positions ``nxt``."""
        ms = self.movers
        self.code[self._mover_cells(ms.phase)[go]] &= ~np.uint8(MOVER)
        ms.phase[...] = np.where(go, nxt, ms.phase)
        ms.wait[...] = np.where(go, 0, ms.wait)
        self._paint_movers()  # repaint all: obstacles may overlap

    def release(self, blocked: BoolArr | None = None) -> None:
        """Put due waiting robots on their start cells when free (and not ``blocked``,
        ``(B, N)``: e.g. a start too close to a robot's body); lower index first. The last of
        a step's updates."""
        if self.next_release > self.t_max:
            return
        waiting = self.status == WAITING
        due = waiting & (self.release_step <= self.t[:, None])
        if blocked is not None:
            due &= ~blocked
        if due.any():
            cand = np.flatnonzero(due)
            start = self.start.reshape(-1)[cand]
            free = (self.code[start] & (ROBOT | MOVER)) == 0
            cand, start = cand[free], start[free]
            win = first_claims(start)
            cand, start = cand[win], start[win]
            if len(cand):
                self.status.reshape(-1)[cand] = ACTIVE
                self.position.reshape(-1)[cand] = start
                self.robot_rc.reshape(-1, 2)[cand] = self.start_rc.reshape(-1, 2)[cand]
                self.code[start] |= ROBOT
                self.events += 1
        self._schedule_release()

    def _schedule_release(self) -> None:
        """The next step at which a waiting robot may be released (``next_release``)."""
        still = self.status == WAITING
        self.next_release = int(self.release_step[still].min()) if still.any() else np.iinfo(np.int64).max
        if still.any() and self.next_release <= self.t_max:
            self.next_release = self.t_max + 1  # a start cell is blocked: try again next step

    # ------------------------------------------------------------------ queries
    def pheromone(self) -> IntArr:
        """``(B, H, W)`` pheromone level of every cell now."""
        grid = self.deposit.reshape(self.batch, self.padded_height, self.padded_width)[:, 1:-1, 1:-1]
        return np.take(self.pheromone_lut, self.t[:, None, None] - grid, mode="clip").astype(np.int64)

    def cells(self, bit: int) -> BoolArr:
        """``(B, H, W)`` cells whose code has ``bit`` set."""
        grid = self.code.reshape(self.batch, self.padded_height, self.padded_width)[:, 1:-1, 1:-1]
        return (grid & bit) != 0

    def occupants(self) -> IntArr:
        """``(B, H, W)`` robot index + 1 on each cell, 0 where no robot stands."""
        out = np.zeros(self.batch * self.cells_per_grid, dtype=np.int64)
        on_grid = self.status != WAITING
        ids = np.broadcast_to(np.arange(self.n_robots) + 1, on_grid.shape)
        out[self.position[on_grid]] = ids[on_grid]
        return out.reshape(self.batch, self.padded_height, self.padded_width)[:, 1:-1, 1:-1]

    def paper_state(self, b: int = 0) -> npt.NDArray[np.int16]:
        """``(H, W)`` grid of environment ``b`` in the paper's cell codes (see
        :func:`~cellular_ants_env.types.paper_cell_codes`): robot over obstacle over
        pheromone over nest over free."""
        codes = paper_cell_codes(self.n_robots, self.levels)
        pher = self.pheromone()[b]
        grid = np.where(self.cells(NEST)[b], codes["nest"], codes["free"])
        grid = np.where(pher > 0, codes["pheromone_first"] - 1 + pher, grid)
        grid = np.where(self.cells(WALL | MOVER)[b], codes["obstacle"], grid)
        occupant = self.occupants()[b]
        grid = np.where(occupant > 0, occupant, grid)  # robot i is code i + 1
        return grid.astype(np.int16)

    def global_states(self, layout: StateLayout) -> npt.NDArray[np.float32]:
        """``(B, S)``: every environment as the global state vector of ``layout`` (see
        :class:`~cellular_ants_env.layout.StateLayout`): the step count, the obstacle, robot,
        nest and pheromone planes, and a row per robot."""
        out = np.empty((self.batch, layout.size), dtype=np.float32)
        out[:, 0] = self.t
        planes = layout.planes(out)
        for name, plane in (
            ("obstacle", self.cells(WALL | MOVER)),
            ("robot", self.cells(ROBOT)),
            ("nest", self.cells(NEST)),
            ("pheromone", self.pheromone()),
        ):
            planes[:, STATE_PLANES.index(name)] = plane
        rows, col = layout.rows(out), layout.columns
        rows[..., col["cell"]] = self.robot_rc
        rows[..., col["nest"]] = self.nest_rc
        rows[..., col["start"]] = self.start_rc
        rows[..., col["heading"]] = MOVES[self.heading]
        rows[..., col["waiting"]] = (self.status == WAITING)[..., None]
        rows[..., col["arrived"]] = (self.status == ARRIVED)[..., None]
        rows[..., col["slot_offset"]] = (self.slot - (self.group_size - 1) / 2.0)[..., None]
        rows[..., col["left"]] = self.neighbour[..., 0:1]
        rows[..., col["right"]] = self.neighbour[..., 1:2]
        return out

    def flags(self, bits: int, cells: IntArr | None = None) -> BoolArr:
        """Whether the global flat ``cells`` (default: every cell, ``(C,)``) have any of ``bits``."""
        return ((self.code if cells is None else self.code[cells]) & bits) != 0

    def geodesic_to_nest(self) -> npt.NDArray[np.float32]:
        """``(B, N)`` geodesic steps from each robot's cell (or start) to its current nest
        (only when the world was built with ``geodesic=True``)."""
        if (self.events, self.link_events) != self._distance_events:  # a swap changes nest ids too
            robots = np.arange(self.batch)[:, None] * self.n_robots + self.nest_id  # (B, N)
            self._distance_base = robots * self.cells_per_grid - self.grid_base[:, None]
            self._distance_events = (self.events, self.link_events)
        return self.nest_distance[self._distance_base + self.position]
