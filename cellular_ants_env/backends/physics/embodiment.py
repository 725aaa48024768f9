"""How a grid scenario becomes an arena of e-puck bodies: the cell length and the static
geometry (the sim layer: it reads scenarios and the configuration, no pymunk)."""

from __future__ import annotations

import math

import numpy as np
import numpy.typing as npt

from cellular_ants_env.backends.physics.epuck import RADIUS
from cellular_ants_env.config import PhysicsOptions
from cellular_ants_env.core.geometry import Ellipse
from cellular_ants_env.core.scenario import Scenario

FloatArr = npt.NDArray[np.float64]

DEFAULT_CELL_MM = 20.0
#: Largest default sensing threshold: readings farther out are too close to the no-hit floor.
MAX_THRESHOLD_MM = 50.0


#: Neighbourhood (in cells) searched by ``required_cell_mm``: pairs or obstacles farther
#: apart cannot constrain a cell of 10 mm (``PhysicsOptions.cell_mm``'s minimum) or more.
SEARCH_CELLS = 8


def required_cell_mm(scenario: Scenario, gap: float) -> float:
    """The smallest cell length (mm) at which e-puck bodies on the scenario's starts and
    nests keep ``gap`` from each other and from the obstacles and the frame (only lengths of
    at least ``(2 * RADIUS + gap) / SEARCH_CELLS`` are told apart)."""
    k = SEARCH_CELLS
    cells = np.unique(np.concatenate([scenario.robot_starts, scenario.robot_nests]), axis=0)  # (P, 2)
    span = np.arange(-k, k + 1)
    offsets = np.stack(np.meshgrid(span, span, indexing="ij"), axis=-1).reshape(-1, 2)  # (S, 2)
    # other starts and nests within the window: the nearest one
    marked = np.zeros((scenario.height + 2 * k, scenario.width + 2 * k), dtype=bool)
    marked[cells[:, 0] + k, cells[:, 1] + k] = True
    around = marked[cells[:, None, 0] + k + offsets[:, 0], cells[:, None, 1] + k + offsets[:, 1]]  # (P, S)
    length = np.hypot(offsets[:, 0], offsets[:, 1])
    nearest = np.where(around & (length > 0), length, np.inf).min(initial=np.inf)
    need = (2 * RADIUS + gap) / nearest
    # obstacles and the frame within the window: the nearest cell square from a cell centre
    wall = np.ones((scenario.height + 2 * k, scenario.width + 2 * k), dtype=bool)
    wall[k:-k, k:-k] = scenario.static_mask
    blocked = wall[cells[:, None, 0] + k + offsets[:, 0], cells[:, None, 1] + k + offsets[:, 1]]
    if (blocked & (length == 0)).any():
        raise ValueError(f"scenario {scenario.name!r}: a start or nest lies on an obstacle")
    square = np.maximum(np.abs(offsets) - 0.5, 0.0)  # centre -> nearest point of that square
    clearance = np.where(blocked, np.hypot(square[:, 0], square[:, 1]), np.inf).min(initial=np.inf)
    return max(need, (RADIUS + gap / 2) / clearance)


def resolve_cell_mm(scenario: Scenario, pc: PhysicsOptions) -> float:
    """The cell length of ``pc.cell_mm`` (checked) or the automatic choice."""
    needed = required_cell_mm(scenario, pc.body_gap_mm)
    if pc.cell_mm is None:
        return max(DEFAULT_CELL_MM, float(math.ceil(needed)))
    if pc.cell_mm < needed:
        raise ValueError(
            f"physics.cell_mm={pc.cell_mm} is too small for scenario {scenario.name!r}: e-puck bodies "
            f"(74 mm) on its starts and nests would touch each other or an obstacle; allowed: "
            f">= {math.ceil(needed)} (or None to choose automatically)"
        )
    return pc.cell_mm


def static_geometry(scenario: Scenario, cell: float) -> tuple[npt.NDArray[np.bool_], FloatArr]:
    """The static obstacles as bodies see them: ``(H, W)`` cells built as boxes (rectangles
    and single cells) and ``(E, 4)`` ellipses ``(x, y, semi-axis x, semi-axis y)`` in mm.

    An ellipse of semi-axes ``a x b`` cells covers the cells whose centres lie inside it; its
    body is the ellipse through the outer edges of those cells, semi-axes ``(a + 1/2) w`` and
    ``(b + 1/2) w``, so the grid's cells and the body agree to within half a cell. On cells
    longer than ``MAX_THRESHOLD_MM`` the sensors cannot see a whole cell ahead, so every
    obstacle is built from its cells: its edges then lie on cell lines, a cell or more away
    from a robot's centre cell, never in between."""
    boxes = np.zeros((scenario.height, scenario.width), dtype=bool)
    ellipses = []
    shapes_as_cells = cell > MAX_THRESHOLD_MM
    for shape in scenario.obstacles:
        if isinstance(shape, Ellipse) and not shapes_as_cells:
            x, y = (shape.col + 0.5) * cell, (shape.row + 0.5) * cell
            ellipses.append((x, y, (shape.radius_cols + 0.5) * cell, (shape.radius_rows + 0.5) * cell))
        else:
            boxes |= shape.mask(scenario.height, scenario.width)
    for r, c in scenario.obstacle_cells:
        boxes[r, c] = True
    return boxes, np.array(ellipses, dtype=np.float64).reshape(-1, 4)
