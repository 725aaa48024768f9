"""The bottleneck assignment: the smallest largest cost over the ways to give each robot its
own nest (pure logic, small teams: a perfect-matching test per candidate threshold)."""

from __future__ import annotations

import numpy as np
import numpy.typing as npt


def has_perfect_matching(allowed: npt.NDArray[np.bool_]) -> bool:
    """Whether the ``(n, n)`` bipartite graph ``allowed[robot, nest]`` matches every robot to a
    nest of its own (augmenting paths, Kuhn's method: O(n^3), plenty for teams of robots)."""
    n = allowed.shape[0]
    owner = [-1] * allowed.shape[1]
    options = [np.flatnonzero(row).tolist() for row in allowed]

    def augment(robot: int, seen: list[bool]) -> bool:
        for nest in options[robot]:
            if not seen[nest]:
                seen[nest] = True
                if owner[nest] < 0 or augment(owner[nest], seen):
                    owner[nest] = robot
                    return True
        return False

    return all(augment(robot, [False] * allowed.shape[1]) for robot in range(n))


def bottleneck_assignment(cost: npt.NDArray[np.int64]) -> int:
    """``min`` over the one-to-one assignments of rows to columns of the ``max`` cost used
    (``cost``: ``(n, n)``); a binary search over the distinct costs."""
    n, m = cost.shape
    if n != m or n == 0:
        raise ValueError(f"bottleneck_assignment needs a square, non-empty cost matrix, got shape {cost.shape}")
    values = np.unique(cost)
    low, high = 0, len(values) - 1  # values[high] always admits a matching
    while low < high:
        mid = (low + high) // 2
        if has_perfect_matching(cost <= values[mid]):
            high = mid
        else:
            low = mid + 1
    return int(values[low])
