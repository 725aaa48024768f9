"""Draw the physics backend: the CA cells (obstacles, nests, the pheromone trail) with the
e-puck bodies on top as discs with a heading mark, and optionally the IR rays (numpy only;
it receives arrays, never the pymunk space)."""

from __future__ import annotations

from typing import Final

import numpy as np
import numpy.typing as npt

from cellular_ants_env.core.world import World
from cellular_ants_env.render.frames import GROUP_COLOURS, cell_colours
from cellular_ants_env.types import ARRIVED, WAITING

RAY_COLOUR: Final = (230, 60, 60)
RAY_SAMPLES: Final[int] = 24


def render_bodies(
    world: World,
    poses: npt.NDArray[np.float64],
    cell_mm: float,
    radius_mm: float,
    cell_px: int,
    rays: tuple[npt.NDArray[np.float64], npt.NDArray[np.float64]] | None = None,
) -> npt.NDArray[np.uint8]:
    """``(H * cell_px, W * cell_px, 3)`` image of environment 0 of a physics world.

    Args:
        poses: ``(N, 3)`` x, y (mm) and angle of every body (NaN while waiting).
        rays: optional ``(starts (K, 2), ends (K, 2))`` IR ray segments in mm.
    """
    img = np.repeat(np.repeat(cell_colours(world, 0), cell_px, axis=0), cell_px, axis=1)
    scale = cell_px / cell_mm  # px per mm
    h, w = img.shape[:2]
    if rays is not None:
        starts, ends = rays
        t = np.linspace(0.0, 1.0, RAY_SAMPLES)[None, :, None]
        points = (starts[:, None, :] + (ends - starts)[:, None, :] * t).reshape(-1, 2) * scale
        _plot(img, points, RAY_COLOUR)
    r_px = radius_mm * scale
    yy, xx = np.mgrid[0:h, 0:w]
    for i in np.flatnonzero(world.status[0] != WAITING):
        x, y, angle = poses[i]
        if not np.isfinite([x, y, angle]).all():
            continue
        cx, cy = x * scale, y * scale
        x0, x1 = max(int(cx - r_px - 1), 0), min(int(cx + r_px + 2), w)
        y0, y1 = max(int(cy - r_px - 1), 0), min(int(cy + r_px + 2), h)
        d2 = (xx[y0:y1, x0:x1] + 0.5 - cx) ** 2 + (yy[y0:y1, x0:x1] + 0.5 - cy) ** 2
        patch = img[y0:y1, x0:x1]
        patch[d2 <= r_px**2] = GROUP_COLOURS[int(world.group[0, i]) % len(GROUP_COLOURS)]
        if world.status[0, i] == ARRIVED:
            patch[(d2 <= r_px**2) & (d2 >= (r_px - max(1.0, r_px / 6)) ** 2)] = 0
        tip = np.linspace(0.0, 0.9 * r_px, max(int(r_px), 2))
        _plot(img, np.stack([cx + tip * np.cos(angle), cy + tip * np.sin(angle)], axis=1), (255, 255, 255))
    return img


def _plot(img: npt.NDArray[np.uint8], points: npt.NDArray[np.float64], colour: tuple[int, int, int]) -> None:
    """Colour the pixels under ``points`` ``(K, 2)`` (x, y in px) that lie in the image."""
    h, w = img.shape[:2]
    px = np.floor(points).astype(np.int64)
    inside = (px[:, 0] >= 0) & (px[:, 0] < w) & (px[:, 1] >= 0) & (px[:, 1] < h)
    img[px[inside, 1], px[inside, 0]] = colour
