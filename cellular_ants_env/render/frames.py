"""Draw one environment of a world to an RGB array (numpy only) or to text.

Colours (RGB): free white; pheromone from pale to deep blue with its level; static obstacle
dark green; moving obstacle brown; nest cell pale grey-green with a darker border; robot of
group g in ``GROUP_COLOURS[g % len]``, with its formation slot number written in white;
an arrived robot gets a black border.
"""

from __future__ import annotations

from typing import Final

import numpy as np
import numpy.typing as npt

from cellular_ants_env.core.world import MOVER, WALL, World
from cellular_ants_env.core.world import NEST as NEST_BIT
from cellular_ants_env.types import ARRIVED, WAITING

CELL_PX: Final[int] = 16
FREE: Final = (255, 255, 255)
OBSTACLE: Final = (34, 85, 51)
MOVING: Final = (140, 90, 40)
NEST: Final = (205, 225, 205)
NEST_BORDER: Final = (120, 160, 120)
PHEROMONE_LOW: Final = np.array([225, 235, 252], dtype=np.float64)
PHEROMONE_HIGH: Final = np.array([20, 70, 200], dtype=np.float64)
GROUP_COLOURS: Final = ((210, 40, 40), (235, 140, 20), (140, 50, 180), (20, 150, 150))

# A 3 x 5 digit font, one string of 15 bits per digit, row by row.
_DIGITS: Final = (
    "111101101101111",
    "010110010010111",
    "111001111100111",
    "111001111001111",
    "101101111001001",
    "111100111001111",
    "111100111101111",
    "111001001001001",
    "111101111101111",
    "111101111001111",
)
_FONT: Final = np.array([[int(b) for b in d] for d in _DIGITS], dtype=bool).reshape(10, 5, 3)


def pheromone_colour(level: npt.NDArray[np.int64], levels: int) -> npt.NDArray[np.uint8]:
    """``(..., 3)`` colour of pheromone ``level`` (0 is white)."""
    frac = (level / levels)[..., None]
    colour = PHEROMONE_LOW + (PHEROMONE_HIGH - PHEROMONE_LOW) * frac
    return np.where(level[..., None] > 0, colour, np.array(FREE, dtype=np.float64)).astype(np.uint8)


def cell_colours(world: World, b: int = 0) -> npt.NDArray[np.uint8]:
    """``(H, W, 3)`` colour of every cell without robots' marks."""
    img = pheromone_colour(world.pheromone()[b], world.levels)
    img[world.cells(NEST_BIT)[b]] = NEST
    img[world.cells(WALL)[b]] = OBSTACLE
    img[world.cells(MOVER)[b]] = MOVING
    return img


def render_rgb(world: World, b: int = 0, cell_px: int = CELL_PX) -> npt.NDArray[np.uint8]:
    """``(H * cell_px, W * cell_px, 3)`` uint8 image of environment ``b``."""
    height, width = world.height, world.width
    img = np.repeat(np.repeat(cell_colours(world, b), cell_px, axis=0), cell_px, axis=1)
    grid = img.reshape(height, cell_px, width, cell_px, 3)
    nest_rows, nest_cols = np.nonzero(world.cells(NEST_BIT)[b] & ~world.cells(WALL | MOVER)[b])
    for edge in (0, -1):
        grid[nest_rows, edge, nest_cols, :] = NEST_BORDER
        grid[nest_rows, :, nest_cols, edge] = NEST_BORDER
    rows, cols = world.robot_rc[b, :, 0], world.robot_rc[b, :, 1]
    scale = max(1, cell_px // 8)
    for i in np.flatnonzero(world.status[b] != WAITING):
        r, c = int(rows[i]), int(cols[i])
        block = grid[r, :, c, :]  # (cell_px, cell_px, 3) view
        block[1:-1, 1:-1] = GROUP_COLOURS[int(world.group[b, i]) % len(GROUP_COLOURS)]
        if world.status[b, i] == ARRIVED:
            block[[0, -1], :] = 0
            block[:, [0, -1]] = 0
        _draw_number(block, int(world.slot[b, i]), scale)
    return img


def _draw_number(block: npt.NDArray[np.uint8], number: int, scale: int) -> None:
    """Write ``number`` in white, centred in ``block``."""
    glyphs = [_FONT[int(d)] for d in str(number)]
    text = np.concatenate([np.pad(g, ((0, 0), (0, 1))) for g in glyphs], axis=1)[:, :-1]
    text = np.repeat(np.repeat(text, scale, axis=0), scale, axis=1)
    h, w = text.shape
    size = block.shape[0]
    if h > size or w > size:
        return
    top, left = (size - h) // 2, (size - w) // 2
    block[top : top + h, left : left + w][text] = 255


def render_text(world: World, b: int = 0) -> str:
    """Text view: ``#`` obstacle, ``M`` moving obstacle, ``N`` nest, ``1``-``9`` pheromone
    (level scaled to 1..9), robots as letters ``a``, ``b``, ... by agent index (``@`` past 26)
    and upper-case once arrived; ``.`` free."""
    pher = world.pheromone()[b]
    scaled = np.ceil(pher * 9 / world.levels).astype(np.int64)
    grid = np.where(pher > 0, scaled.astype(str), ".").astype("<U1")
    grid[world.cells(NEST_BIT)[b]] = "N"
    grid[world.cells(WALL)[b]] = "#"
    grid[world.cells(MOVER)[b]] = "M"
    rows, cols = world.robot_rc[b, :, 0], world.robot_rc[b, :, 1]
    for i in np.flatnonzero(world.status[b] != WAITING):
        letter = chr(ord("a") + i) if i < 26 else "@"
        grid[rows[i], cols[i]] = letter.upper() if world.status[b, i] == ARRIVED else letter
    return "\n".join("".join(row) for row in grid) + "\n"
