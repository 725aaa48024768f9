"""Observations of every robot of a batch in one vectorised pass (numpy only).

See :mod:`cellular_ants_env.layout` for the fields. The result is a fresh ``float32`` array:
nothing in it is a view of the world's state.
"""

from __future__ import annotations

import numpy as np
import numpy.typing as npt

from cellular_ants_env.core.kernels import moore_offsets, pheromone_levels
from cellular_ants_env.core.world import World
from cellular_ants_env.layout import ObservationLayout
from cellular_ants_env.types import ARRIVED, MOVES, WAITING


def observe(world: World, layout: ObservationLayout, radio_range: int | None) -> npt.NDArray[np.float32]:
    """``(B, N, D)`` observations of all robots of ``world``."""
    batch, n = world.batch, world.n_robots
    sl = layout.slices
    out = np.empty((batch, n, layout.size), dtype=np.float32)
    position = world.position
    waiting = world.status == WAITING  # (B, N)
    patch = position[..., None] + moore_offsets(world.padded_width)  # (B, N, 9) flat cells
    out[..., sl["obstacle"]] = world.wall.reshape(-1)[patch] | world.mover.reshape(-1)[patch]
    out[..., sl["robot"]] = world.occupant.reshape(-1)[patch] != 0
    out[..., sl["pheromone"]] = pheromone_levels(
        world.deposit.reshape(-1)[patch], world.t[:, None, None], world.period, world.levels
    )
    out[..., sl["nest"]] = world.nest_cell.reshape(-1)[patch]
    if waiting.any():
        out[..., : sl["nest"].stop][waiting] = 0.0
    out[..., sl["heading"]] = MOVES[world.heading]

    row, col = world.to_rc(position)
    rc = np.stack([row, col], axis=-1)  # (B, N, 2)
    nest_rc = np.stack(world.to_rc(world.nest), axis=-1)
    start_rc = np.stack(world.to_rc(world.start), axis=-1)
    out[..., sl["to_nest"]] = nest_rc - rc
    out[..., sl["from_start"]] = rc - start_rc
    out[..., sl["slot_offset"]] = (world.slot - (world.group_size - 1) / 2.0)[..., None]

    b_idx = np.arange(batch)[:, None]
    for side, name in enumerate(("left", "right")):
        mate = world.neighbour[..., side]  # (B, N), -1 when the slot has no neighbour there
        safe = np.maximum(mate, 0)
        offset = rc[b_idx, safe] - rc  # (B, N, 2)
        present = (mate >= 0) & (world.status[b_idx, safe] != WAITING) & ~waiting
        if radio_range is not None:
            present &= np.abs(offset).max(axis=-1) <= radio_range
        field = out[..., sl[name]]
        field[..., 0] = present
        field[..., 1:] = offset * present[..., None]
    out[..., sl["waiting"]] = waiting[..., None]
    out[..., sl["arrived"]] = (world.status == ARRIVED)[..., None]
    return out
