"""The observation layout's action masks against a loop reference."""

from __future__ import annotations

import numpy as np

from cellular_ants_env.layout import ObservationLayout
from cellular_ants_env.types import MOVES


def masks_reference(layout: ObservationLayout, obs: np.ndarray) -> np.ndarray:
    """Robot by robot, move by move: a move is allowed when the Moore cell it enters holds
    neither an obstacle nor a robot and the robot is on the grid and not arrived."""
    out = np.zeros((len(obs), 9), dtype=np.int8)
    for k, o in enumerate(obs):
        idle = layout.get(o, "waiting")[0] > 0.5 or layout.get(o, "arrived")[0] > 0.5
        out[k, 0] = 1
        for action in range(1, 9):
            cell = (MOVES[action, 0] + 1) * 3 + (MOVES[action, 1] + 1)
            blocked = layout.get(o, "obstacle")[cell] > 0.5 or layout.get(o, "robot")[cell] > 0.5
            out[k, action] = int(not idle and not blocked)
    return out


def test_action_masks_agree_with_the_loop_reference() -> None:
    layout = ObservationLayout(21, 25, 10, 5)
    rng = np.random.default_rng(0)
    low, high = layout.bounds()
    for _ in range(50):
        obs = rng.uniform(low, high, size=(12, layout.size)).astype(np.float32)
        for name in ("obstacle", "robot", "nest", "waiting", "arrived", "left_present", "right_present"):
            obs[:, layout.slices[name]] = rng.random((12, layout.slices[name].stop - layout.slices[name].start)) < 0.3
        got = layout.action_masks(obs)
        assert got.dtype == np.int8 and np.array_equal(got, masks_reference(layout, obs))
