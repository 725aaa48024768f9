"""Observations of every robot of a batch in one vectorised pass (numpy only).

See :mod:`cellular_ants_env.layout` for the fields. Every call returns a fresh ``float32``
array: nothing in it is a view of the world's state. Fields that change only on events
(release, arrival, slot swap) are kept in a template refreshed when ``World.events`` moves.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from cellular_ants_env.core.kernels import moore_offsets
from cellular_ants_env.core.world import FRAME, MOVER, NEST, NEST_RC, ROBOT, START_RC, WALL, World
from cellular_ants_env.layout import MATE_CELLS, NEAR_CELLS, ObservationLayout
from cellular_ants_env.types import ARRIVED, MOVES, WAITING

#: ``CODE_CHANNELS[k, code]``: channel ``k`` (obstacle, robot, nest) of a cell's bit set; the
#: obstacle channel is 2 on the frame (the grid's edge), 1 on an obstacle.
CODE_CHANNELS = np.array(
    [
        [2.0 if c & FRAME else float((c & (WALL | MOVER)) != 0) for c in range(32)],
        [(c & ROBOT) != 0 for c in range(32)],
        [(c & NEST) != 0 for c in range(32)],
    ],
    dtype=np.float32,
)
MOVES_F32 = MOVES.astype(np.float32)


@dataclass(frozen=True)
class SensedCells:
    """Moore channels a backend's sensors read, for some robots of environment 0: they take
    the place of the channels read off the cell codes (e.g. IR rays and ground sensors).

    Attributes:
        robots: ``(K,)`` robot indices.
        obstacle, robot: ``(K, 9)`` Moore cells seen as an obstacle / a robot (the frame, the
            grid's edge, reads 2 in the observation whatever the sensors say: the arena is known).
        pheromone: ``(K, 9)`` pheromone levels read.
    """

    robots: npt.NDArray[np.int64]
    obstacle: npt.NDArray[np.bool_]
    robot: npt.NDArray[np.bool_]
    pheromone: npt.NDArray[np.float64] | npt.NDArray[np.int64]


class Observer:
    """Builds ``(B, N, D)`` observations of a world; one per world and layout."""

    def __init__(self, world: World, layout: ObservationLayout, radio_range: int | None) -> None:
        if layout.names[:4] != ("obstacle", "robot", "nest", "pheromone"):
            raise ValueError("Observer needs the layout's first fields to be obstacle, robot, nest, pheromone")
        self.layout = layout
        self.radio_range = radio_range
        self.moore = moore_offsets(world.padded_width)
        sl = layout.slices
        self.cells_end = sl["pheromone"].stop  # the four Moore channels come first
        self.points = slice(sl["to_nest"].start, sl["right"].stop)  # to_nest, to_start, left, right
        self._events = -1
        self._link_events = -1

    def _refresh(self, world: World) -> None:
        """Rebuild the event-driven fields (presence, slot, flags) and the point indices."""
        b, n, sl = world.batch, world.n_robots, self.layout.slices
        status = world.status
        b_idx = np.arange(b)[:, None]
        waiting = status == WAITING
        robot = b_idx * n + np.arange(n)  # (B, N) global robot index
        self.template = np.zeros((b, n, self.layout.size), dtype=np.float32)
        self.template[..., sl["waiting"]] = waiting[..., None]
        self.template[..., sl["arrived"]] = (status == ARRIVED)[..., None]
        self.pheromone_lut = world.pheromone_lut.astype(np.float32)  # a reset may change the period
        pair = np.arange(2)
        self.self_idx = np.tile(robot[..., None] * 2 + pair, (1, 1, 4))  # the robot's own (row, col)
        self.waiting = waiting if waiting.any() else None
        self._refresh_links(world)
        self._events = world.events

    def _refresh_links(self, world: World) -> None:
        """The fields that depend on the formation neighbours and slots (after a slot swap)."""
        b, n, sl = world.batch, world.n_robots, self.layout.slices
        status = world.status
        b_idx = np.arange(b)[:, None]
        waiting = status == WAITING
        robot = b_idx * n + np.arange(n)
        point_idx = np.empty((b, n, 4), dtype=np.int64)  # (row, col) pairs of coords.reshape(-1, 2)
        point_idx[..., 0] = NEST_RC * b * n + robot
        point_idx[..., 1] = START_RC * b * n + robot
        for side, name in enumerate(("left", "right")):
            mate = world.neighbour[..., side]
            safe = np.maximum(mate, 0)
            present = (mate >= 0) & (status[b_idx, safe] != WAITING) & ~waiting
            self.template[..., sl[f"{name}_present"]] = present[..., None]
            point_idx[..., 2 + side] = np.where(present, b_idx * n + safe, robot)  # self: offset 0
        self.template[..., sl["slot_offset"]] = (world.slot - (world.group_size - 1) / 2.0)[..., None]
        self.point_idx = (point_idx[..., None] * 2 + np.arange(2)).reshape(b, n, 8)  # into coords.reshape(-1)
        self._link_events = world.link_events

    def observe(self, world: World, sensed: SensedCells | None = None) -> npt.NDArray[np.float32]:
        """``(B, N, D)`` observations of all robots of ``world`` now; the Moore channels of
        the robots in ``sensed`` (environment 0) are the ones their sensors read."""
        if world.events != self._events:
            self._refresh(world)
        elif world.link_events != self._link_events:
            self._refresh_links(world)
        b, n = world.batch, world.n_robots
        out = self.template.copy()
        patch = world.position[..., None] + self.moore  # (B, N, 9) flat cells
        channels = np.take(CODE_CHANNELS, world.code[patch], axis=1)  # (3, B, N, 9)
        out[..., : self.cells_end - 9].reshape(b, n, 3, 9)[...] = channels.transpose(1, 2, 0, 3)
        now = world.t_max if b == 1 else world.t[:, None, None]
        age = now - world.deposit[patch]
        out[..., self.cells_end - 9 : self.cells_end] = np.take(self.pheromone_lut, age, mode="clip")
        sl = self.layout.slices
        if sensed is not None and len(sensed.robots):
            view = out[0, sensed.robots]
            frame = (world.code[patch[0, sensed.robots]] & FRAME) != 0  # the arena's edge is known
            view[:, sl["obstacle"]] = np.where(frame, 2.0, sensed.obstacle)
            view[:, sl["robot"]] = sensed.robot
            view[:, sl["pheromone"]] = sensed.pheromone
            out[0, sensed.robots] = view
        if self.waiting is not None:
            out[..., : self.cells_end][self.waiting] = 0.0
        out[..., sl["heading"]] = np.take(MOVES_F32, world.heading, axis=0)
        points = world.coords.reshape(-1)
        rel = points[self.point_idx] - points[self.self_idx]  # (B, N, 8): nest, start, left, right
        if self.radio_range is not None:
            mates = rel[..., 4:].reshape(b, n, 2, 2)
            heard = np.abs(mates).max(axis=-1) <= self.radio_range  # (B, N, 2)
            mates *= heard[..., None]
            out[..., sl["left_present"]] *= heard[..., 0:1]
            out[..., sl["right_present"]] *= heard[..., 1:2]
        out[..., self.points] = rel
        size_free_fields(out, rel, self.layout)
        return out


def size_free_fields(out: npt.NDArray[np.float32], rel: npt.NDArray[np.int64], layout: ObservationLayout) -> None:
    """Write ``nest_dir``, ``nest_near``, ``left_near`` and ``right_near`` into ``out``
    ``(B, N, D)`` from ``rel`` ``(B, N, 8)``: the (row, col) offsets to the nest, the start and
    the left and right neighbours as observed. Computed in float64, stored as float32 (the
    compiled kernel does the same arithmetic)."""
    sl = layout.slices
    to_nest = rel[..., 0:2]
    squared = (to_nest * to_nest).sum(axis=-1)  # exact integers
    length = np.sqrt(squared.astype(np.float64))
    out[..., sl["nest_dir"]] = np.where(squared[..., None] > 0, to_nest / np.maximum(length, 1.0)[..., None], 0.0)
    out[..., sl["nest_near"]] = (NEAR_CELLS / (NEAR_CELLS + np.abs(to_nest).max(axis=-1)))[..., None]
    mates = np.clip(rel[..., 4:8], -MATE_CELLS, MATE_CELLS) / float(MATE_CELLS)
    out[..., sl["left_near"]] = mates[..., 0:2]
    out[..., sl["right_near"]] = mates[..., 2:4]


def observe_reference(world: World, layout: ObservationLayout, radio_range: int | None) -> npt.NDArray[np.float32]:
    """Loop reference of :meth:`Observer.observe`, robot by robot and cell by cell."""
    b_total, n = world.batch, world.n_robots
    sl = layout.slices
    out = np.zeros((b_total, n, layout.size), dtype=np.float32)
    hp, wp = world.padded_height, world.padded_width
    code = world.code.reshape(b_total, hp, wp)
    deposit = world.deposit.reshape(b_total, hp, wp)

    def rc_of(flat: int) -> tuple[int, int]:
        local = flat % world.cells_per_grid
        return local // wp - 1, local % wp - 1

    for b in range(b_total):
        for i in range(n):
            o = out[b, i]
            r, c = rc_of(int(world.position[b, i]))
            waiting = world.status[b, i] == WAITING
            if not waiting:
                for k in range(9):
                    cell = int(code[b, r + 1 + k // 3 - 1, c + 1 + k % 3 - 1])
                    age = int(world.t[b]) - int(deposit[b, r + 1 + k // 3 - 1, c + 1 + k % 3 - 1])
                    o[sl["obstacle"].start + k] = 2.0 if cell & FRAME else float((cell & (WALL | MOVER)) != 0)
                    o[sl["robot"].start + k] = (cell & ROBOT) != 0
                    o[sl["nest"].start + k] = (cell & NEST) != 0
                    o[sl["pheromone"].start + k] = min(max(world.levels - age // world.period, 0), world.levels)
            o[sl["heading"]] = MOVES[int(world.heading[b, i])]
            nr, nc = rc_of(int(world.nest[b, i]))
            sr, sc = rc_of(int(world.start[b, i]))
            o[sl["to_nest"]] = (nr - r, nc - c)
            o[sl["to_start"]] = (sr - r, sc - c)
            for side, name in enumerate(("left", "right")):
                mate = int(world.neighbour[b, i, side])
                if mate < 0 or waiting or world.status[b, mate] == WAITING:
                    continue
                mr, mc = rc_of(int(world.position[b, mate]))
                if radio_range is not None and max(abs(mr - r), abs(mc - c)) > radio_range:
                    continue
                o[sl[name]] = (mr - r, mc - c)
                o[sl[f"{name}_present"]] = 1.0
            o[sl["slot_offset"]] = world.slot[b, i] - (world.group_size - 1) / 2.0
            o[sl["waiting"]] = waiting
            o[sl["arrived"]] = world.status[b, i] == ARRIVED
            dr, dc = nr - r, nc - c
            if dr or dc:
                o[sl["nest_dir"]] = (dr / math.sqrt(dr * dr + dc * dc), dc / math.sqrt(dr * dr + dc * dc))
            o[sl["nest_near"]] = NEAR_CELLS / (NEAR_CELLS + max(abs(dr), abs(dc)))
            for name in ("left", "right"):
                o[sl[f"{name}_near"]] = [min(max(v, -MATE_CELLS), MATE_CELLS) / MATE_CELLS for v in o[sl[name]]]
    return out
