"""The line formation, defined once (numpy only).

A formation pair is a robot and its right-hand formation neighbour (the next slot of its
subgroup). A pair *counts* while both robots are on the grid (released) and not both arrived;
it *deviates* by the difference of the two robots' Chebyshev distances to their nests (0 when
they are level, as in a straight line advancing together). The episode metric
``formation_error`` averages the counted pairs' deviations over pairs and steps; the rollout
records each subgroup's largest deviation after every step (:func:`group_deviation`).
"""

from __future__ import annotations

import numpy as np
import numpy.typing as npt

from cellular_ants_env.types import ARRIVED, WAITING

IntArr = npt.NDArray[np.int64]
BoolArr = npt.NDArray[np.bool_]


def counted_pairs(status: npt.NDArray[np.int8], neighbour: IntArr) -> BoolArr:
    """``(B, N)``: whether the pair (robot i, its right neighbour) counts now.

    Args:
        status: ``(B, N)`` robot status codes (``WAITING``, ``ACTIVE``, ``ARRIVED``).
        neighbour: ``(B, N, 2)`` left and right neighbour indices, -1 where none.
    """
    b_idx = np.arange(status.shape[0])[:, None]
    right = neighbour[..., 1]
    mate = status[b_idx, np.maximum(right, 0)]
    return (right >= 0) & (status != WAITING) & (mate != WAITING) & ~((status == ARRIVED) & (mate == ARRIVED))


def remaining_distance(robot_rc: IntArr, nest_rc: IntArr) -> npt.NDArray[np.float32]:
    """``(B, N)`` Chebyshev distance of each robot (a waiting robot: its start) to its nest."""
    return np.abs(nest_rc - robot_rc).max(axis=-1).astype(np.float32)


def pair_deviation(remaining: npt.NDArray[np.float32], neighbour: IntArr) -> npt.NDArray[np.float32]:
    """``(B, N)`` deviation of every pair (robot i, its right neighbour); 0 where i has none."""
    b_idx = np.arange(remaining.shape[0])[:, None]
    right = neighbour[..., 1]
    return np.where(right >= 0, np.abs(remaining - remaining[b_idx, np.maximum(right, 0)]), 0.0).astype(np.float32)


def group_deviation(
    status: npt.NDArray[np.int8], neighbour: IntArr, group: IntArr, remaining: npt.NDArray[np.float32], n_groups: int
) -> npt.NDArray[np.float64]:
    """``(B, G)`` largest deviation of a counted pair in each subgroup now: 0 when no pair
    counts, -1 while no robot of the subgroup is on the grid."""
    counted = counted_pairs(status, neighbour)
    dev = np.where(counted, pair_deviation(remaining, neighbour), 0.0)
    b = status.shape[0]
    out = np.zeros((b, n_groups), dtype=np.float64)
    b_idx = np.broadcast_to(np.arange(b)[:, None], group.shape)
    np.maximum.at(out, (b_idx, group), dev)
    released = np.zeros((b, n_groups), dtype=bool)
    np.logical_or.at(released, (b_idx, group), status != WAITING)
    return np.where(released, out, -1.0)
