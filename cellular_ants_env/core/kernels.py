"""Vectorised CA kernels over flat cell indices, each with a loop reference.

The grids of a batch of ``B`` environments are stored padded by a one-cell obstacle frame
and flattened: cell ``(b, r, c)`` of the unpadded map has the global flat index
``b * Hp * Wp + (r + 1) * Wp + (c + 1)`` with ``Hp = H + 2`` and ``Wp = W + 2``. The Moore
patch of any on-grid cell is then a plain gather at ``index + offsets``.
"""

from __future__ import annotations

import numpy as np
import numpy.typing as npt

from cellular_ants_env.types import MOORE, MOVES

IntArr = npt.NDArray[np.int64]
BoolArr = npt.NDArray[np.bool_]


def flat_offsets(offsets: IntArr, padded_width: int) -> IntArr:
    """Flat-index offsets of ``(d_row, d_col)`` pairs on a grid ``padded_width`` wide."""
    return np.ascontiguousarray(offsets[:, 0] * padded_width + offsets[:, 1])


def move_offsets(padded_width: int) -> IntArr:
    """``(9,)`` flat offset of each action of ``MOVES``."""
    return flat_offsets(MOVES, padded_width)


def moore_offsets(padded_width: int) -> IntArr:
    """``(9,)`` flat offset of each cell of the Moore patch, in ``MOORE`` order."""
    return flat_offsets(MOORE, padded_width)


def pheromone_levels(deposit_step: npt.NDArray[np.integer], now: npt.ArrayLike, period: int, levels: int) -> IntArr:
    """Pheromone level of cells last marked at ``deposit_step``, seen at step ``now``.

    A cell marked at step ``s`` holds level ``L`` during steps ``s .. s + period - 1``,
    ``L - 1`` during the next ``period`` steps, and so on down to 0 (free) from step
    ``s + L * period`` on. Never-marked cells carry a very negative ``deposit_step``.
    """
    age = np.asarray(now, dtype=np.int64) - deposit_step  # broadcasting
    return np.clip(levels - age // period, 0, levels)


def pheromone_table(levels: int, period: int) -> IntArr:
    """``table[age]``: the level of a cell marked ``age`` steps ago, for ``age`` in
    ``0 .. levels * period`` (the last entry, 0, serves every older age with ``mode="clip"``)."""
    return pheromone_levels(np.zeros(1, dtype=np.int64), np.arange(levels * period + 1), period, levels)


def pheromone_levels_reference(deposit_step: int, now: int, period: int, levels: int) -> int:
    """Loop reference of :func:`pheromone_levels`: evaporate one level per ``period`` steps."""
    if deposit_step > now:
        return levels
    level = levels
    for step in range(deposit_step + 1, now + 1):
        if (step - deposit_step) % period == 0:
            level = max(level - 1, 0)
        if level == 0:
            break
    return level


def first_claims(targets: IntArr) -> BoolArr:
    """For each entry, whether it is the first (lowest position) to claim its target.

    ``targets`` is 1-D; entries are in priority order (lower position wins).
    """
    order = np.argsort(targets, kind="stable")
    sorted_targets = targets[order]
    first_sorted = np.ones(len(targets), dtype=bool)
    first_sorted[1:] = sorted_targets[1:] != sorted_targets[:-1]
    winners = np.zeros(len(targets), dtype=bool)
    winners[order[first_sorted]] = True
    return winners


def resolve_moves(
    target: IntArr, moving: BoolArr, target_open: BoolArr, scratch: IntArr | None = None
) -> tuple[IntArr, BoolArr]:
    """Decide which robots move, given their targets (1-D, in priority order).

    The rule (synchronous, from the state at the start of the step): a robot that asks to
    move goes to its target unless the target is closed (``target_open`` is False: an
    obstacle, the frame, or a cell a robot occupied at the start of the step), or is also
    claimed by a robot earlier in the order (lower agent index, lower batch index). Robots
    that would swap cells both target occupied cells, so neither moves.

    ``scratch``, when given, is an int64 array over all cells filled with ``NO_CLAIM``
    (left so on return); with it many candidates are resolved by a scatter-min instead of a
    sort.

    Returns:
        ``(moved, collided)``: the indices of the robots that move (ascending), and a mask
        of the robots whose requested move did not happen (they collided).
    """
    wants_open = moving & target_open
    candidates = np.flatnonzero(wants_open)
    collided = moving ^ wants_open  # moving into a closed cell
    if len(candidates) <= 1:
        return candidates, collided
    cells = target[candidates]
    if scratch is not None and len(candidates) > SMALL:
        np.minimum.at(scratch, cells, candidates)  # the lowest index claiming each cell
        first = scratch[cells] == candidates
        scratch[cells] = NO_CLAIM
    elif _has_duplicates(cells):
        first = first_claims(cells)
    else:
        return candidates, collided
    collided[candidates[~first]] = True
    return candidates[first], collided


#: Below this many candidates a Python set finds duplicate targets fastest.
SMALL = 64
#: Value of an unclaimed cell in the ``scratch`` array of :func:`resolve_moves`.
NO_CLAIM = np.iinfo(np.int64).max


def _has_duplicates(values: IntArr) -> bool:
    if len(values) <= SMALL:  # a set is cheaper than a sort for a few values
        return len(set(values.tolist())) < len(values)
    ordered = np.sort(values)
    return bool((ordered[1:] == ordered[:-1]).any())


def resolve_moves_reference(
    target: list[int], moving: list[bool], target_open: list[bool]
) -> tuple[list[int], list[bool]]:
    """Loop reference of :func:`resolve_moves`."""
    claimed: set[int] = set()
    moved = [False] * len(target)
    for i, (cell, wants, open_) in enumerate(zip(target, moving, target_open)):
        if wants and open_ and cell not in claimed:
            claimed.add(cell)
            moved[i] = True
    collided = [w and not m for w, m in zip(moving, moved)]
    return [i for i, m in enumerate(moved) if m], collided
