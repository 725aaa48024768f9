"""The go-to-point controller of a differential-drive robot (pure numpy, all robots at once).

Per robot: with the bearing error ``alpha`` to the target, turn in place while ``|alpha|``
exceeds ``TURN_TOLERANCE``, else drive with ``v = min(v_max, K_RHO * rho)`` and
``omega = K_ALPHA * alpha``; when the target lies behind (``|alpha| > 90 deg``) drive
backwards instead, so no turn exceeds 90 degrees; stop within ``STOP_RADIUS``. The wheel
speeds are then limited to the e-puck's, keeping the curvature.
"""

from __future__ import annotations

from typing import Final

import numpy as np
import numpy.typing as npt

from cellular_ants_env.backends.physics.epuck import MAX_SPEED, wheel_limited

FloatArr = npt.NDArray[np.float64]
BoolArr = npt.NDArray[np.bool_]

K_RHO: Final[float] = 10.0  # 1/s
K_ALPHA: Final[float] = 10.0  # 1/s
TURN_TOLERANCE: Final[float] = np.radians(4.0)
STOP_RADIUS: Final[float] = 1.0  # mm


def wrap(angle: FloatArr) -> FloatArr:
    """Angles wrapped to ``[-pi, pi)``."""
    return (angle + np.pi) % (2 * np.pi) - np.pi


def drive_commands(pose: FloatArr, target: FloatArr, enabled: BoolArr) -> tuple[FloatArr, FloatArr]:
    """Forward speed ``v`` (mm/s, negative backwards) and turn rate ``omega`` (rad/s).

    Args:
        pose: ``(N, 3)`` x, y, angle.
        target: ``(N, 2)`` target points.
        enabled: ``(N,)`` robots that drive (the others get 0, 0).
    """
    dx, dy = target[:, 0] - pose[:, 0], target[:, 1] - pose[:, 1]
    rho = np.hypot(dx, dy)
    alpha = wrap(np.arctan2(dy, dx) - pose[:, 2])
    backward = np.abs(alpha) > np.pi / 2
    alpha -= np.copysign(np.pi, alpha) * backward  # the target behind: drive backwards
    go = enabled & (rho > STOP_RADIUS)
    speed = np.minimum(K_RHO * rho, MAX_SPEED)
    speed *= (go & (np.abs(alpha) <= TURN_TOLERANCE)) * (1.0 - 2.0 * backward)
    omega = K_ALPHA * alpha * go
    return wheel_limited(speed, omega)


def drive_reference(pose: FloatArr, target: FloatArr, enabled: BoolArr) -> tuple[FloatArr, FloatArr]:
    """Loop version of :func:`drive_commands` (for tests)."""
    n = len(pose)
    v_out, w_out = np.zeros(n), np.zeros(n)
    for i in range(n):
        dx, dy = target[i] - pose[i, :2]
        rho = float(np.hypot(dx, dy))
        if not enabled[i] or rho <= STOP_RADIUS:
            continue
        alpha = float(wrap(np.array(np.arctan2(dy, dx) - pose[i, 2])))
        sign = 1.0
        if abs(alpha) > np.pi / 2:
            alpha, sign = float(wrap(np.array(alpha - np.pi))), -1.0
        v = sign * min(MAX_SPEED, K_RHO * rho) if abs(alpha) <= TURN_TOLERANCE else 0.0
        lv, lw = wheel_limited(np.array([v]), np.array([K_ALPHA * alpha]))
        v_out[i], w_out[i] = lv[0], lw[0]
    return v_out, w_out
