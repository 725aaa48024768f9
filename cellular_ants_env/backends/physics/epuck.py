"""The e-puck's body, drive and sensors as numbers (mm, kg, s, rad), and the sensor models.

Sources: the Webots e-puck model (bounding cylinder, masses, wheel and motor limits, the
distance sensors' and ground sensors' lookup tables) and the paper (36 IR sensors every
10 degrees, Eq. 9.9's Gaussian kernel). Pure numpy: no pymunk here.
"""

from __future__ import annotations

from typing import Final

import numpy as np
import numpy.typing as npt

FloatArr = npt.NDArray[np.float64]

RADIUS: Final[float] = 37.0  # collision cylinder radius, mm
MASS: Final[float] = 0.16  # body 0.15 kg + two wheels of 0.005 kg (e-puck 1)
WHEEL_RADIUS: Final[float] = 20.0  # mm
AXLE: Final[float] = 52.0  # distance between the wheels, mm
MAX_WHEEL_SPEED: Final[float] = 6.28  # rad/s (1000 motor steps/s)
MAX_SPEED: Final[float] = MAX_WHEEL_SPEED * WHEEL_RADIUS  # 125.6 mm/s

#: IR distance sensor lookup table: distance (mm) -> value, and relative noise std.
IR_TABLE: Final = np.array(
    [
        [0.0, 4095.0, 0.002],
        [5.0, 2133.33, 0.003],
        [10.0, 1465.73, 0.007],
        [15.0, 601.46, 0.0406],
        [20.0, 383.84, 0.01472],
        [30.0, 234.93, 0.0241],
        [40.0, 158.03, 0.0287],
        [50.0, 120.0, 0.04225],
        [60.0, 104.09, 0.03065],
        [70.0, 67.19, 0.04897],
    ]
)
IR_RANGE: Final[float] = 70.0  # mm: beyond the table's last row the value stays 67.19
N_RAYS: Final[int] = 36  # the paper's modified e-puck: one IR sensor every 10 degrees
RAY_STEP: Final[float] = 2 * np.pi / N_RAYS

#: Ground sensor lookup table (distance to the floor, mm -> value); white floor reads ~900.
GROUND_TABLE: Final = np.array([[0.0, 1000.0, 0.002], [16.0, 300.0, 0.004]])
GROUND_HEIGHT: Final[float] = 2.3  # mm: white reads 899, black 497 (the stock controllers' constants)


def ir_value(distance: npt.ArrayLike) -> FloatArr:
    """IR reading for a surface at ``distance`` mm (``inf``: nothing in range)."""
    d = np.minimum(np.asarray(distance, dtype=np.float64), IR_RANGE)
    return np.interp(d, IR_TABLE[:, 0], IR_TABLE[:, 1])


def ir_noise_std(value: FloatArr) -> FloatArr:
    """Noise std of IR readings ``value`` (the table's relative std at the same distance)."""
    # the table is monotone in distance: interpolate the relative noise on the value axis
    rel = np.interp(value, IR_TABLE[::-1, 1], IR_TABLE[::-1, 2])
    return rel * value


def ground_value(grey: npt.ArrayLike) -> FloatArr:
    """Ground sensor reading over a floor of grey level ``grey`` (1 white .. 0 black).

    Infra-red reflection: the apparent distance is ``h / f`` with ``f = 0.2 + 0.8 grey``.
    """
    f = 0.2 + 0.8 * np.asarray(grey, dtype=np.float64)
    return np.interp(GROUND_HEIGHT / f, GROUND_TABLE[:, 0], GROUND_TABLE[:, 1])


def ground_noise_std(value: FloatArr) -> FloatArr:
    """Noise std of ground readings ``value`` (the table's relative std at the same distance)."""
    rel = np.interp(value, GROUND_TABLE[::-1, 1], GROUND_TABLE[::-1, 2])
    return rel * value


def ground_grey(value: npt.ArrayLike) -> FloatArr:
    """The inverse of :func:`ground_value`: grey level from a reading (clipped to 0..1)."""
    v = np.asarray(value, dtype=np.float64)
    (d0, v0, _), (d1, v1, _) = GROUND_TABLE
    distance = d0 + (v - v0) * (d1 - d0) / (v1 - v0)
    f = GROUND_HEIGHT / np.maximum(distance, 1e-9)
    return np.clip((f - 0.2) / 0.8, 0.0, 1.0)


def kernel_weights(offsets: npt.ArrayLike, sigma: float = RAY_STEP) -> FloatArr:
    """Weights of the rays in one Moore direction's sector from their angular offsets to the
    sector's centre: a Gaussian of std one sensor pitch, normalised over the sector (last axis).

    Offsets 0, +-10, +-20 degrees give (0.0545, 0.2442, 0.4026, 0.2442, 0.0545): Eq. 9.9's
    kernel, whose printed 0.2242 we read as a typo (the printed weights sum to 0.96).
    Offsets +-5, +-15 degrees (a diagonal cell's four sensors) give (0.1345, 0.3655, ...).
    """
    w = np.exp(-0.5 * (np.asarray(offsets, dtype=np.float64) / sigma) ** 2)
    return w / w.sum(axis=-1, keepdims=True)


def wheel_limited(v: FloatArr, omega: FloatArr) -> tuple[FloatArr, FloatArr]:
    """Scale ``(v, omega)`` so that neither wheel exceeds ``MAX_WHEEL_SPEED`` (the curvature
    is kept). ``v`` in mm/s, ``omega`` in rad/s."""
    peak = (np.abs(v) + np.abs(omega) * (AXLE / 2)) / WHEEL_RADIUS  # the faster wheel's speed
    scale = MAX_WHEEL_SPEED / np.maximum(peak, MAX_WHEEL_SPEED)
    return v * scale, omega * scale
