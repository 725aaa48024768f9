"""The batched CA world: state arrays with a leading batch dimension and the step update.

``B`` environments of the same size (``H x W``, ``N`` robots, same levels and evaporation)
are stepped together; a single environment is ``B = 1``. Cells are addressed by global flat
indices into padded grids (see :mod:`cellular_ants_env.core.kernels`); robots by
``(b, i)``. Nothing here allocates per cell on a step: the cost of a step grows with the
number of robots (and of moving-obstacle cells), not with the grid's area.

Order of one step, all from the state at the start of the step:

1. robots move (:func:`~cellular_ants_env.core.kernels.resolve_moves`);
2. every cell a robot left is marked with the top pheromone level;
3. robots standing on their nest arrive (and stay there as occupied cells);
4. moving obstacles that are due advance one cell unless that would cover a robot;
5. waiting robots whose release step has come enter their start cell if it is free.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Final

import numpy as np
import numpy.typing as npt

from cellular_ants_env.core.kernels import first_claims, move_offsets, resolve_moves
from cellular_ants_env.core.scenario import Scenario
from cellular_ants_env.types import ACTIVE, ARRIVED, MOVE_LENGTHS, WAITING

#: ``deposit_step`` of a cell that was never marked.
NEVER: Final[int] = -(2**30)

IntArr = npt.NDArray[np.int64]
BoolArr = npt.NDArray[np.bool_]


@dataclass
class StepOutcome:
    """What one step did, per robot ``(B, N)``."""

    moved: BoolArr
    collided: BoolArr
    arrived_now: BoolArr
    released_now: BoolArr
    step_length: npt.NDArray[np.float64]


@dataclass
class MovingSet:
    """Moving obstacles of the batch, padded to ``M`` obstacles, ``T`` track positions and
    ``F`` cells per footprint. Padding cells point at flat index 0 of each grid (a corner of
    the obstacle frame), so they never block or free anything."""

    frames: IntArr  # (B, M, T, F) global flat cell indices of each footprint
    track_len: IntArr  # (B, M), 0 for padding obstacles
    period: IntArr  # (B, M)
    phase: IntArr  # (B, M) current track position
    wait: IntArr  # (B, M) steps since the last move


class World:
    """State of ``B`` environments and the CA update. Integer indices only."""

    def __init__(self, scenarios: list[Scenario]) -> None:
        first = scenarios[0]
        for s in scenarios[1:]:
            if (s.height, s.width, s.n_robots, s.group_size, s.levels, s.evaporation_period) != (
                first.height,
                first.width,
                first.n_robots,
                first.group_size,
                first.levels,
                first.evaporation_period,
            ):
                raise ValueError(
                    "World: every scenario of a batch must share height, width, robot count, group "
                    f"size, levels and evaporation_period; {s.name!r} differs from {first.name!r}"
                )
        self.batch = len(scenarios)
        self.height, self.width = first.height, first.width
        self.padded_height, self.padded_width = first.height + 2, first.width + 2
        self.cells_per_grid = self.padded_height * self.padded_width
        self.n_robots = first.n_robots
        self.group_size = first.group_size
        self.levels = first.levels
        self.period = first.evaporation_period
        self.moves = move_offsets(self.padded_width)
        self.grid_base = np.arange(self.batch, dtype=np.int64) * self.cells_per_grid  # (B,)
        self.reset(scenarios)

    # ------------------------------------------------------------------ reset
    def reset(self, scenarios: list[Scenario]) -> None:
        """Lay out ``scenarios`` (one per batch entry) at step 0."""
        if len(scenarios) != self.batch:
            raise ValueError(f"World.reset needs {self.batch} scenarios, got {len(scenarios)}")
        shape = (self.batch, self.padded_height, self.padded_width)
        inner = (slice(None), slice(1, -1), slice(1, -1))
        self.scenarios = list(scenarios)
        self.wall = np.ones(shape, dtype=bool)
        self.wall[inner] = np.stack([s.static_mask for s in scenarios])
        self.mover = np.zeros(shape, dtype=bool)
        self.occupant = np.zeros(shape, dtype=np.int16)  # robot index + 1, 0 when empty
        self.deposit = np.full(shape, NEVER, dtype=np.int32)
        self.nest_cell = np.zeros(shape, dtype=bool)
        self.t = np.zeros(self.batch, dtype=np.int64)

        to_flat = self.to_flat
        self.start = np.stack([to_flat(s.robot_starts) for s in scenarios]) + self.grid_base[:, None]
        self.nest = np.stack([to_flat(s.robot_nests) for s in scenarios]) + self.grid_base[:, None]
        self.nest_id = np.tile(np.arange(self.n_robots, dtype=np.int64), (self.batch, 1))
        self.release_step = np.stack([s.release_steps for s in scenarios]).astype(np.int64)
        self.slot = np.tile(np.arange(self.n_robots, dtype=np.int64) % self.group_size, (self.batch, 1))
        self.group = np.tile(np.arange(self.n_robots, dtype=np.int64) // self.group_size, (self.batch, 1))
        self.nest_cell.reshape(-1)[self.nest.reshape(-1)] = True
        self._link_neighbours()
        # (B, N, H*W) geodesic distance to each nest id, flat over the unpadded map
        self.nest_distance = np.stack([s.nest_distances.reshape(self.n_robots, -1) for s in scenarios])

        self.position = self.start.copy()  # (B, N); meaningful only while not WAITING
        self.status = np.full((self.batch, self.n_robots), WAITING, dtype=np.int8)
        self.heading = np.zeros((self.batch, self.n_robots), dtype=np.int64)  # last action that moved
        self.arrival_step = np.full((self.batch, self.n_robots), -1, dtype=np.int64)
        self.movers = self._build_movers(scenarios)
        self._paint_movers()
        self._release()

    def _link_neighbours(self) -> None:
        """``neighbour[b, i] = (left, right)`` robot indices of robot i's formation
        neighbours in its group (slot - 1 and slot + 1), -1 where the slot has none."""
        size = self.group_size
        slot_robot = np.empty((self.batch, self.n_robots // size, size), dtype=np.int64)
        b_idx = np.arange(self.batch)[:, None]
        slot_robot[b_idx, self.group, self.slot] = np.arange(self.n_robots)
        padded = np.pad(slot_robot, ((0, 0), (0, 0), (1, 1)), constant_values=-1)  # (B, G, S + 2)
        left = padded[b_idx, self.group, self.slot]  # slot - 1 in padded terms
        right = padded[b_idx, self.group, self.slot + 2]
        self.neighbour = np.stack([left, right], axis=-1)  # (B, N, 2)

    def to_flat(self, cells: npt.ArrayLike) -> IntArr:
        """Local flat indices (within one padded grid) of unpadded ``(row, col)`` cells."""
        rc = np.asarray(cells, dtype=np.int64).reshape(-1, 2)
        return (rc[:, 0] + 1) * self.padded_width + (rc[:, 1] + 1)

    def to_rc(self, flat: IntArr) -> tuple[IntArr, IntArr]:
        """Unpadded ``(row, col)`` of global flat indices."""
        local = flat % self.cells_per_grid
        row, col = np.divmod(local, self.padded_width)
        return row - 1, col - 1

    def _build_movers(self, scenarios: list[Scenario]) -> MovingSet:
        tracks = [s.moving_tracks for s in scenarios]
        n_max = max((len(t) for t in tracks), default=0)
        t_max = max((len(tr) for t in tracks for tr, _ in t), default=1)
        f_max = max((int(fr[0].sum()) for t in tracks for _, fr in t), default=1)
        frames = np.zeros((self.batch, n_max, t_max, f_max), dtype=np.int64)
        track_len = np.zeros((self.batch, n_max), dtype=np.int64)
        period = np.ones((self.batch, n_max), dtype=np.int64)
        for b, (scenario, per_env) in enumerate(zip(scenarios, tracks)):
            frames[b] = self.grid_base[b]
            for m, ((track, footprints), spec) in enumerate(zip(per_env, scenario.moving_obstacles)):
                for k in range(len(track)):
                    cells = self.to_flat(np.argwhere(footprints[k])) + self.grid_base[b]
                    frames[b, m, k, : len(cells)] = cells
                track_len[b, m] = len(track)
                period[b, m] = spec.period
        zeros = np.zeros((self.batch, n_max), dtype=np.int64)
        return MovingSet(frames, track_len, period, zeros.copy(), zeros.copy())

    def _mover_cells(self, phase: IntArr) -> IntArr:
        """``(B, M, F)`` footprint cells of every moving obstacle at ``phase``."""
        ms = self.movers
        b_idx, m_idx = np.indices(phase.shape)
        return ms.frames[b_idx, m_idx, phase]

    def _paint_movers(self) -> None:
        flat = self.mover.reshape(-1)
        flat[self._mover_cells(self.movers.phase)] = True
        flat[self.grid_base] = False  # padding cells point at the frame corner
        self.wall.reshape(-1)[self.grid_base] = True

    # ------------------------------------------------------------------ step
    def step(self, actions: IntArr) -> StepOutcome:
        """Advance every environment by one CA step. ``actions`` is ``(B, N)`` in 0..8."""
        occupant = self.occupant.reshape(-1)
        active = self.status == ACTIVE  # (B, N)
        position = self.position.reshape(-1)
        target = (self.position + self.moves[actions]).reshape(-1)
        moving = (active & (actions != 0)).reshape(-1)
        target_open = ~self.wall.reshape(-1)[target] & ~self.mover.reshape(-1)[target] & (occupant[target] == 0)
        moved, collided = resolve_moves(target, moving, target_open)
        left = position[moved]
        entered = target[moved]
        now = self.t + 1
        robot_ids = occupant[left]
        occupant[left] = 0
        occupant[entered] = robot_ids
        self.deposit.reshape(-1)[left] = np.repeat(now, self.n_robots)[moved]
        position[moved] = entered
        self.heading.reshape(-1)[moved] = actions.reshape(-1)[moved]
        moved_2d = moved.reshape(self.batch, self.n_robots)
        arrived_now = active & (self.position == self.nest)
        self.status[arrived_now] = ARRIVED
        self.arrival_step[arrived_now] = np.broadcast_to(now[:, None], arrived_now.shape)[arrived_now]
        self.t = now
        if self.movers.track_len.size:
            self._advance_movers()
        released = self._release()
        step_length = np.where(moved_2d, MOVE_LENGTHS[actions], 0.0)
        return StepOutcome(moved_2d, collided.reshape(moved_2d.shape), arrived_now, released, step_length)

    def _advance_movers(self) -> None:
        ms = self.movers
        ms.wait += 1
        due = (ms.wait >= ms.period) & (ms.track_len > 1)
        if not due.any():
            return
        nxt = np.where(due, (ms.phase + 1) % np.maximum(ms.track_len, 1), ms.phase)
        cells = self._mover_cells(nxt)  # (B, M, F)
        clear = (self.occupant.reshape(-1)[cells] == 0).all(axis=-1)
        go = due & clear
        if not go.any():
            return
        flat = self.mover.reshape(-1)
        flat[self._mover_cells(ms.phase)[go]] = False
        ms.phase = np.where(go, nxt, ms.phase)
        ms.wait = np.where(go, 0, ms.wait)
        self._paint_movers()

    def _release(self) -> BoolArr:
        """Put due waiting robots on their start cells when free; lower index first."""
        due = (self.status == WAITING) & (self.release_step <= self.t[:, None])
        released = np.zeros_like(due)
        if not due.any():
            return released
        cand = np.flatnonzero(due)
        start = self.start.reshape(-1)[cand]
        free = (self.occupant.reshape(-1)[start] == 0) & ~self.mover.reshape(-1)[start]
        cand, start = cand[free], start[free]
        win = first_claims(start)
        cand, start = cand[win], start[win]
        released.reshape(-1)[cand] = True
        self.status.reshape(-1)[cand] = ACTIVE
        self.position.reshape(-1)[cand] = start
        self.occupant.reshape(-1)[start] = (cand % self.n_robots + 1).astype(np.int16)
        return released

    # ------------------------------------------------------------------ queries
    def pheromone(self) -> npt.NDArray[np.int64]:
        """``(B, H, W)`` pheromone level of every cell now."""
        dep = self.deposit[:, 1:-1, 1:-1]
        age = self.t[:, None, None] - dep
        return np.clip(self.levels - age // self.period, 0, self.levels)

    def geodesic_to_nest(self) -> IntArr:
        """``(B, N)`` geodesic steps from each robot's cell (or start) to its current nest."""
        row, col = self.to_rc(self.position)
        local = row * self.width + col
        b_idx = np.arange(self.batch)[:, None]
        return self.nest_distance[b_idx, self.nest_id, local].astype(np.int64)
