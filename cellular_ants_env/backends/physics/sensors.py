"""Simulated sensors: 36 IR rays, their combination into Moore cells, ground sensors.

The IR rays are cast in numpy against the obstacle cells (static obstacles, moving obstacles
at their current cells, and the frame around the grid: the same boxes the pymunk arena is
built from) and against the other robots' circles; :func:`cast_rays_pymunk` does the same
with pymunk's segment queries and is the loop reference of :func:`cast_rays`.

Moore directions in the world frame: direction ``k`` of :data:`SECTOR_MOORE` is the sector
of width 45 degrees around angle ``45 k`` (``x`` east, ``y`` south: 0 = E, 90 = S).
"""

from __future__ import annotations

from typing import Final

import numpy as np
import numpy.typing as npt

from cellular_ants_env.backends.physics.epuck import (
    IR_RANGE,
    IR_TABLE,
    N_RAYS,
    RADIUS,
    RAY_STEP,
    ground_grey,
    ground_noise_std,
    ground_value,
    ir_noise_std,
    ir_value,
    kernel_weights,
)
from cellular_ants_env.types import MOORE

FloatArr = npt.NDArray[np.float64]
BoolArr = npt.NDArray[np.bool_]
IntArr = npt.NDArray[np.int64]

#: Moore (3x3 row-major) index of the world sector around angle 45 k: E, SE, S, SW, W, NW, N, NE.
SECTOR_MOORE: Final = np.array([5, 8, 7, 6, 3, 0, 1, 2], dtype=np.int64)
NEIGHBOURS: Final = np.array([0, 1, 2, 3, 5, 6, 7, 8], dtype=np.int64)
MAX_CANDIDATES: Final[int] = 8
#: The weakest IR reading taken for a hit: four noise deviations above the no-hit floor.
SEEN_VALUE: Final[float] = float(IR_TABLE[-1, 1] * (1 + 4 * IR_TABLE[-1, 2]))
#: Ground sensors across a cell (in cell lengths) and the paper's kernel over them.
GROUND_SPOTS: Final = np.array([-0.4, -0.2, 0.0, 0.2, 0.4])
GROUND_KERNEL: Final = kernel_weights(np.radians([-20.0, -10.0, 0.0, 10.0, 20.0]))


def ray_angles(angles: FloatArr) -> FloatArr:
    """``(N, 36)`` world angles of every robot's IR rays (sensor k at heading + 10 k deg)."""
    return angles[:, None] + RAY_STEP * np.arange(N_RAYS)


def cast_rays(
    centres: FloatArr, angles: FloatArr, occupied: BoolArr, cell: float, ellipses: FloatArr | None = None
) -> tuple[FloatArr, BoolArr]:
    """Distance from the body's edge to the first hit of every IR ray, within ``IR_RANGE``.

    Args:
        centres: ``(N, 2)`` centres (mm) of the robots in the arena; each senses the others.
        angles: ``(N, 36)`` ray angles.
        occupied: ``(H + 2, W + 2)`` padded obstacle cells (the frame is row/column 0 and -1);
            padded cell ``(i, j)`` covers ``[(j - 1) w, j w) x [(i - 1) w, i w)``.
        cell: cell length ``w``.
        ellipses: ``(E, 4)`` static ellipses ``(x, y, semi-axis x, semi-axis y)`` in mm.

    Returns:
        ``(N, 36)`` distances (``inf``: nothing in range) and whether the hit is a robot.
    """
    ux, uy = np.cos(angles), np.sin(angles)  # (N, R)
    ox = centres[:, 0:1] + RADIUS * ux + cell  # padded coordinates
    oy = centres[:, 1:2] + RADIUS * uy + cell
    wall = np.full(angles.shape, np.inf)
    near = near_obstacles(centres, occupied, cell)  # broad phase: only robots with cells in reach
    if near.any():
        wall[near] = _cast_cells(ox[near], oy[near], ux[near], uy[near], occupied, cell)
    if ellipses is not None and len(ellipses):
        wall = np.minimum(wall, _cast_ellipses(centres, ox - cell, oy - cell, ux, uy, ellipses))
    candidates = robot_candidates(centres)
    robot = np.full(angles.shape, np.inf)
    crowded = (candidates >= 0).any(axis=1)
    if crowded.any():
        robot[crowded] = _cast_circles(
            centres, ox[crowded] - cell, oy[crowded] - cell, ux[crowded], uy[crowded], candidates[crowded]
        )
    hit_robot = robot < wall
    distance = np.minimum(wall, robot)
    distance[distance > IR_RANGE] = np.inf
    return distance, hit_robot & np.isfinite(distance)


#: Side of the hash cells that find the robots near each robot: under 74 / sqrt(2) mm, so a
#: hash cell holds at most one body centre (bodies never overlap by more than the slop).
HASH_MM: Final[float] = 36.0


def robot_candidates(centres: FloatArr) -> IntArr:
    """``(N, K)`` indices of the other robots whose bodies an IR ray of each robot can reach
    (``-1`` padding), found through a spatial hash of the centres."""
    n = len(centres)
    if n < 2:
        return np.full((n, 0), -1, dtype=np.int64)
    reach = 2 * RADIUS + IR_RANGE
    k = int(np.ceil(reach / HASH_MM))
    key = np.floor(centres / HASH_MM).astype(np.int64)  # (N, 2) x, y hash cells
    key -= key.min(axis=0) - k
    shape = key.max(axis=0) + k + 1
    table = np.full((int(shape[1]), int(shape[0])), -1, dtype=np.int64)
    table[key[:, 1], key[:, 0]] = np.arange(n)  # at most one centre per hash cell
    span = np.arange(-k, k + 1)
    window = table[key[:, 1, None, None] + span[None, :, None], key[:, 0, None, None] + span[None, None, :]]
    window = window.reshape(n, -1)  # (N, (2k+1)^2)
    window[window == np.arange(n)[:, None]] = -1
    safe = np.maximum(window, 0)
    gap = centres[safe] - centres[:, None, :]
    dist2 = np.where(window >= 0, (gap**2).sum(axis=-1), np.inf)
    m = min(MAX_CANDIDATES, dist2.shape[1])
    nearest = np.argpartition(dist2, m - 1, axis=1)[:, :m]
    chosen = np.take_along_axis(window, nearest, axis=1)
    close = np.take_along_axis(dist2, nearest, axis=1) <= reach**2
    return np.where(close, chosen, -1)


def near_obstacles(centres: FloatArr, occupied: BoolArr, cell: float) -> BoolArr:
    """``(N,)`` robots with an occupied cell within ``RADIUS + IR_RANGE`` of their centre's
    cell box (a box sum over an integral image of the padded grid)."""
    hp, wp = occupied.shape
    integral = np.zeros((hp + 1, wp + 1), dtype=np.int64)
    integral[1:, 1:] = occupied.cumsum(axis=0).cumsum(axis=1)
    reach = RADIUS + IR_RANGE
    lo = np.floor((centres - reach) / cell).astype(np.int64) + 1  # padded (x, y) cells
    hi = np.floor((centres + reach) / cell).astype(np.int64) + 2  # exclusive
    x0, y0 = np.clip(lo[:, 0], 0, wp), np.clip(lo[:, 1], 0, hp)
    x1, y1 = np.clip(hi[:, 0], 0, wp), np.clip(hi[:, 1], 0, hp)
    total = integral[y1, x1] - integral[y0, x1] - integral[y1, x0] + integral[y0, x0]
    return total > 0


def _cast_cells(ox: FloatArr, oy: FloatArr, ux: FloatArr, uy: FloatArr, occupied: BoolArr, cell: float) -> FloatArr:
    """First crossing into an occupied cell along each ray (grid traversal over a fixed
    number of line crossings per axis)."""
    hp, wp = occupied.shape
    k = np.arange(int(np.ceil(IR_RANGE / cell)) + 1)  # crossings per axis
    col0, row0 = np.floor(ox / cell), np.floor(oy / cell)
    with np.errstate(divide="ignore", invalid="ignore"):
        # vertical lines x = (col0 + 1 + k) w going east, (col0 - k) w going west
        line_x = np.where(ux[..., None] > 0, col0[..., None] + 1 + k, col0[..., None] - k) * cell
        t_x = (line_x - ox[..., None]) / ux[..., None]
        line_y = np.where(uy[..., None] > 0, row0[..., None] + 1 + k, row0[..., None] - k) * cell
        t_y = (line_y - oy[..., None]) / uy[..., None]
    t_x = np.where(np.isfinite(t_x) & (t_x >= 0), t_x, np.inf)
    t_y = np.where(np.isfinite(t_y) & (t_y >= 0), t_y, np.inf)
    # cell entered at each crossing: step past the line by half a cell along the other axis
    col_x = col0[..., None] + np.where(ux[..., None] > 0, 1 + k, -1 - k)
    row_x = np.floor((oy[..., None] + np.where(np.isfinite(t_x), t_x, 0) * uy[..., None]) / cell)
    row_y = row0[..., None] + np.where(uy[..., None] > 0, 1 + k, -1 - k)
    col_y = np.floor((ox[..., None] + np.where(np.isfinite(t_y), t_y, 0) * ux[..., None]) / cell)
    t = np.concatenate([t_x, t_y, np.zeros_like(t_x[..., :1])], axis=-1)
    rows = np.concatenate([row_x, row_y, row0[..., None]], axis=-1).astype(np.int64)
    cols = np.concatenate([col_x, col_y, col0[..., None]], axis=-1).astype(np.int64)
    inside = (rows >= 0) & (rows < hp) & (cols >= 0) & (cols < wp)
    blocked = ~inside | occupied[np.clip(rows, 0, hp - 1), np.clip(cols, 0, wp - 1)]
    return np.where(blocked & (t <= IR_RANGE), t, np.inf).min(axis=-1)


def _cast_ellipses(
    centres: FloatArr, ox: FloatArr, oy: FloatArr, ux: FloatArr, uy: FloatArr, ellipses: FloatArr
) -> FloatArr:
    """First hit of each ray with the ellipses that can be in reach (in each ellipse's frame
    scaled to the unit circle, a ray is a line and the hit a quadratic's smaller root)."""
    out = np.full(ox.shape, np.inf)
    reach = RADIUS + IR_RANGE
    for x, y, sx, sy in ellipses.tolist():
        gap_x = np.maximum(np.abs(centres[:, 0] - x) - sx, 0.0)  # to the ellipse's bounding box
        gap_y = np.maximum(np.abs(centres[:, 1] - y) - sy, 0.0)
        near = gap_x**2 + gap_y**2 < reach**2
        if not near.any():
            continue
        px, py = (ox[near] - x) / sx, (oy[near] - y) / sy  # ray origin, unit-circle frame
        vx, vy = ux[near] / sx, uy[near] / sy
        a = vx**2 + vy**2
        b = px * vx + py * vy
        c = px**2 + py**2 - 1.0
        disc = b**2 - a * c
        t = np.where(c <= 0, 0.0, (-b - np.sqrt(np.maximum(disc, 0.0))) / a)
        hit = (disc >= 0) & (t >= 0)
        out[near] = np.minimum(out[near], np.where(hit, t, np.inf))
    return out


def _cast_circles(
    centres: FloatArr, ox: FloatArr, oy: FloatArr, ux: FloatArr, uy: FloatArr, candidates: IntArr
) -> FloatArr:
    """First hit of each ray with the candidate robots' circles (``candidates``: ``(N, K)``)."""
    if candidates.shape[1] == 0:
        return np.full(ox.shape, np.inf)
    valid = candidates >= 0
    other = centres[np.maximum(candidates, 0)]  # (N, K, 2)
    px = other[:, None, :, 0] - ox[..., None]  # (N, R, K) ray origin -> centre
    py = other[:, None, :, 1] - oy[..., None]
    b = px * ux[..., None] + py * uy[..., None]
    c = px**2 + py**2 - RADIUS**2
    disc = b**2 - c
    t = np.where(c <= 0, 0.0, b - np.sqrt(np.maximum(disc, 0.0)))
    hit = valid[:, None, :] & (disc >= 0) & (t >= 0)
    return np.where(hit, t, np.inf).min(axis=-1)


def cast_rays_pymunk(space: object, centres: FloatArr, angles: FloatArr, groups: IntArr) -> tuple[FloatArr, BoolArr]:
    """The loop reference of :func:`cast_rays`: pymunk segment queries from the body's edge.

    ``groups[i]`` is robot i's shape filter group (its own shape is skipped).
    """
    import pymunk

    from cellular_ants_env.backends.physics.arena import CAT_ROBOT

    assert isinstance(space, pymunk.Space)
    n, r = angles.shape
    distance = np.full((n, r), np.inf)
    robot = np.zeros((n, r), dtype=bool)
    for i in range(n):
        query = pymunk.ShapeFilter(group=int(groups[i]))
        for j in range(r):
            u = np.array([np.cos(angles[i, j]), np.sin(angles[i, j])])
            start = centres[i] + RADIUS * u
            hit = space.segment_query_first(tuple(start), tuple(start + IR_RANGE * u), 0.0, query)
            if hit is not None:
                distance[i, j] = hit.alpha * IR_RANGE
                robot[i, j] = bool(hit.shape.filter.categories & CAT_ROBOT)
    return distance, robot


def ir_readings(distance: FloatArr, rng: np.random.Generator | None) -> FloatArr:
    """IR values of the distances, with the table's noise when ``rng`` is given."""
    value = ir_value(distance)
    if rng is not None:
        value = np.clip(value + rng.normal(size=value.shape) * ir_noise_std(value), 0.0, 4095.0)
    return value


def swept_cells(
    angles: FloatArr, value: FloatArr, hit_robot: BoolArr, obstacle_mm: float, robot_mm: float
) -> tuple[BoolArr, BoolArr]:
    """The body-clearance rule: Moore cells ``(N, 9)`` toward which the body, moved
    ``obstacle_mm`` (``robot_mm`` for robots; times sqrt 2 on diagonals), would touch a
    point an IR ray saw. Each reading is turned back into a distance through the table, so
    this needs nothing the sensors do not give."""
    n = len(angles)
    distance = ir_distance(value)  # (N, R), inf: nothing seen
    who, ray = np.nonzero(np.isfinite(distance))  # only the rays that saw something
    rho = RADIUS + distance[who, ray]  # (K,)
    psi = angles[who, ray, None] - np.arange(8) * (np.pi / 4)  # (K, 8)
    lateral = rho[:, None] * np.sin(psi)
    forward = rho[:, None] * np.cos(psi)
    ahead = (forward > 0) & (np.abs(lateral) < RADIUS)
    reach = forward - np.sqrt(np.maximum(RADIUS**2 - lateral**2, 0.0))
    move = np.where(np.arange(8) % 2 == 1, np.sqrt(2.0), 1.0)  # odd sectors are diagonal
    is_robot = hit_robot[who, ray, None]
    obstacle_hit = ahead & ~is_robot & (reach < obstacle_mm * move)
    robot_hit = ahead & is_robot & (reach < robot_mm * move)
    by_sector = np.zeros((n, 8), dtype=bool), np.zeros((n, 8), dtype=bool)
    for out, hit in zip(by_sector, (obstacle_hit, robot_hit)):
        k, sector = np.nonzero(hit)
        out[who[k], sector] = True
    obstacle = np.zeros((n, 9), dtype=bool)
    robot = np.zeros((n, 9), dtype=bool)
    obstacle[:, SECTOR_MOORE] = by_sector[0]
    robot[:, SECTOR_MOORE] = by_sector[1] & ~by_sector[0]
    return obstacle, robot


def ir_distance(value: FloatArr) -> FloatArr:
    """The inverse of the IR table: distance (mm) of a reading; ``inf`` for readings within
    four noise deviations of the no-hit floor (``SEEN_VALUE``), which noise alone can give."""
    distance = np.interp(value, IR_TABLE[::-1, 1], IR_TABLE[::-1, 0])
    return np.where(value > SEEN_VALUE, distance, np.inf)


def sense_cells(
    angles: FloatArr, value: FloatArr, hit_robot: BoolArr, obstacle_mm: float, robot_mm: float
) -> tuple[BoolArr, BoolArr]:
    """Obstacle and robot Moore cells ``(N, 9)``: the paper's kernel rule
    (:func:`moore_cells`) or the body-clearance rule (:func:`swept_cells`)."""
    obstacle, robot = moore_cells(angles, value, hit_robot, float(ir_value(obstacle_mm)), float(ir_value(robot_mm)))
    swept_obstacle, swept_robot = swept_cells(angles, value, hit_robot, obstacle_mm, robot_mm)
    obstacle |= swept_obstacle
    robot = (robot | swept_robot) & ~obstacle
    return with_body_rule(obstacle, robot)


def moore_cells(
    angles: FloatArr, value: FloatArr, hit_robot: BoolArr, obstacle_threshold: float, robot_threshold: float
) -> tuple[BoolArr, BoolArr]:
    """Obstacle and robot Moore cells ``(N, 9)`` from the IR values (Eq. 9.9).

    Each ray belongs to the sector of its world angle; the sector's value is the Gaussian
    kernel-weighted sum of its rays' values (:func:`~cellular_ants_env.backends.physics.epuck.kernel_weights`:
    the paper's 5-sensor kernel for 5 rays, our 4-sensor one for 4). The cell is occupied
    when the value exceeds the threshold; it is a robot cell when the rays that saw robots
    carry more of the signal above the no-hit floor than those that saw obstacles.
    """
    n = len(angles)
    sector = np.round(angles / (np.pi / 4)).astype(np.int64) % 8  # (N, R)
    offset = angles - sector * (np.pi / 4)
    offset = (offset + np.pi) % (2 * np.pi) - np.pi
    weight = np.exp(-0.5 * (offset / RAY_STEP) ** 2)
    slot = (np.arange(n)[:, None] * 8 + sector).reshape(-1)
    total_w = np.bincount(slot, weight.reshape(-1), minlength=8 * n)
    floor = float(ir_value(np.inf))
    signal = weight * value
    excess = weight * np.maximum(value - floor, 0.0)
    combined = np.bincount(slot, signal.reshape(-1), minlength=8 * n) / np.maximum(total_w, 1e-12)
    from_robots = np.bincount(slot, np.where(hit_robot, excess, 0).reshape(-1), minlength=8 * n)
    from_walls = np.bincount(slot, np.where(hit_robot, 0, excess).reshape(-1), minlength=8 * n)
    robotish = (from_robots > from_walls).reshape(n, 8)
    combined = combined.reshape(n, 8)
    obstacle = np.zeros((n, 9), dtype=bool)
    robot = np.zeros((n, 9), dtype=bool)
    obstacle[:, SECTOR_MOORE] = ~robotish & (combined > obstacle_threshold)
    robot[:, SECTOR_MOORE] = robotish & (combined > robot_threshold)
    return with_body_rule(obstacle, robot)


#: ``(diagonal, axial, axial)`` Moore indices: a diagonal move needs both its axial parts free.
DIAGONAL_PARTS: Final = np.array([(0, 1, 3), (2, 1, 5), (6, 7, 3), (8, 7, 5)], dtype=np.int64)


def with_body_rule(obstacle: BoolArr, robot: BoolArr) -> tuple[BoolArr, BoolArr]:
    """A body wider than a cell cannot cut a corner: a diagonal cell is also an obstacle (or
    a robot) when one of its two axial cells is, unless it is already the other kind."""
    for diagonal, a, b in DIAGONAL_PARTS.tolist():
        free = ~obstacle[:, diagonal] & ~robot[:, diagonal]
        obstacle[:, diagonal] |= free & (obstacle[:, a] | obstacle[:, b])
        robot[:, diagonal] |= free & ~obstacle[:, diagonal] & (robot[:, a] | robot[:, b])
    return obstacle, robot


def moore_cells_reference(
    angles: FloatArr, value: FloatArr, hit_robot: BoolArr, obstacle_threshold: float, robot_threshold: float
) -> tuple[BoolArr, BoolArr]:
    """Loop version of :func:`moore_cells` (for tests)."""
    n, r = angles.shape
    floor = float(ir_value(np.inf))
    obstacle = np.zeros((n, 9), dtype=bool)
    robot = np.zeros((n, 9), dtype=bool)
    for i in range(n):
        for k in range(8):
            members, offsets = [], []
            for j in range(r):
                sector = int(np.round(angles[i, j] / (np.pi / 4))) % 8
                if sector == k:
                    members.append(j)
                    offsets.append((angles[i, j] - k * np.pi / 4 + np.pi) % (2 * np.pi) - np.pi)
            if not members:
                continue
            w = kernel_weights(np.array(offsets))
            vals = value[i, members]
            combined = float((w * vals).sum())
            excess = w * np.maximum(vals - floor, 0)
            robotish = excess[hit_robot[i, members]].sum() > excess[~hit_robot[i, members]].sum()
            cell = SECTOR_MOORE[k]
            obstacle[i, cell] = not robotish and combined > obstacle_threshold
            robot[i, cell] = robotish and combined > robot_threshold
    return with_body_rule(obstacle, robot)


def ground_levels(
    centres: FloatArr, pheromone: IntArr, levels: int, cell: float, rng: np.random.Generator | None
) -> tuple[IntArr, IntArr]:
    """Pheromone levels ``(N, 9)`` read by the down-looking sensors, and the true levels.

    Five down-looking sensors look at the floor across each Moore cell, one cell length from
    the centre (and five across the robot's own cell), at offsets -0.4 .. 0.4 cell lengths
    perpendicular to the direction. The trail's grey level is ``1 - level / L`` (black =
    strongest); each reading goes through the e-puck ground sensor's table and its noise;
    the five are combined with the paper's 5-tap Gaussian kernel, turned back into a grey
    level and rounded to the nearest pheromone level. The true level is the one under the
    middle sensor.
    """
    h, w = pheromone.shape
    step = MOORE[:, ::-1].astype(np.float64)  # (9, 2) x, y
    across = np.stack([-step[:, 1], step[:, 0]], axis=1)
    across[4] = (1.0, 0.0)
    across /= np.hypot(across[:, 0], across[:, 1])[:, None]
    spots = GROUND_SPOTS[:, None, None] * across[None]  # (5, 9, 2)
    points = centres[None, :, None, :] + cell * (step[None, None] + spots[:, None])  # (5, N, 9, 2)
    cols = np.floor(points[..., 0] / cell).astype(np.int64)
    rows = np.floor(points[..., 1] / cell).astype(np.int64)
    inside = (rows >= 0) & (rows < h) & (cols >= 0) & (cols < w)
    level = np.where(inside, pheromone[np.clip(rows, 0, h - 1), np.clip(cols, 0, w - 1)], 0)
    value = ground_value(1.0 - level / levels)
    if rng is not None:
        value = value + rng.normal(size=value.shape) * ground_noise_std(value)
    combined = np.tensordot(GROUND_KERNEL, value, axes=1)  # (N, 9)
    sensed = np.rint((1.0 - ground_grey(combined)) * levels).astype(np.int64)
    return np.clip(sensed, 0, levels), level[2]
