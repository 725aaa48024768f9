"""Named scenarios: the paper's 2-D CA experiments (Sect. 9.3.2, Fig. 9.10).

The chapter gives the parameters (21 x 25 cells, 100 steps, two subgroups of five robots in a
line in the first row, the second released 25 steps after the first, 10 pheromone levels,
evaporation one level per 10 steps) but not the obstacles' exact cells, so the geometry is
ours: 21 rows by 25 columns, starts in row 0 at columns 2, 7, 12, 17, 22 (four free cells
between robots), group 0's nests in row 20 below them and group 1's in row 19 (robots stay on
their nests when they arrive, so a later group needs its own row). The obstacles sit on the
lines of slots 1, 2 and 3, so the three middle robots must bypass them.
"""

from __future__ import annotations

import numpy as np

from cellular_ants_env.core.geometry import Ellipse, MovingObstacle, Rect
from cellular_ants_env.core.scenario import Scenario
from cellular_ants_env.scenarios.webots import WEBOTS_PRESETS

PAPER_HEIGHT = 21
PAPER_WIDTH = 25
PAPER_COLUMNS = (2, 7, 12, 17, 22)
PAPER_STARTS = tuple((0, c) for c in PAPER_COLUMNS)
PAPER_NESTS = (tuple((20, c) for c in PAPER_COLUMNS), tuple((19, c) for c in PAPER_COLUMNS))


def paper_scenario(name: str, description: str, **shapes: object) -> Scenario:
    """A scenario on the paper's grid and team with the given obstacle fields."""
    return Scenario(
        name=name,
        height=PAPER_HEIGHT,
        width=PAPER_WIDTH,
        starts=PAPER_STARTS,
        nests=PAPER_NESTS,
        description=description,
        **shapes,  # type: ignore[arg-type]
    )


def paper_rect() -> Scenario:
    """Fig. 9.10a: rectangular obstacles."""
    return paper_scenario(
        "paper_rect",
        "The paper's 2-D CA experiment with rectangular obstacles (Fig. 9.10a).",
        obstacles=(Rect(6, 5, 4, 9), Rect(12, 15, 3, 5)),
    )


def paper_ellipse() -> Scenario:
    """Fig. 9.10b: elliptical obstacles."""
    return paper_scenario(
        "paper_ellipse",
        "The paper's 2-D CA experiment with elliptical obstacles (Fig. 9.10b).",
        obstacles=(Ellipse(7.5, 9.0, 2.5, 4.5), Ellipse(13.0, 17.5, 2.0, 2.5)),
    )


def paper_dynamic() -> Scenario:
    """The paper's setting with a moving obstacle beside a static one."""
    return paper_scenario(
        "paper_dynamic",
        "The paper's 2-D CA setting with a static rectangle and a rectangle that sweeps "
        "back and forth across the lines of slots 3 and 4, one cell every 2 steps.",
        obstacles=(Rect(6, 5, 4, 9),),
        moving_obstacles=(MovingObstacle(Rect(12, 14, 2, 3), waypoints=((0, 6),), period=2, mode="bounce"),),
    )


PRESETS = {
    "paper_rect": paper_rect,
    "paper_ellipse": paper_ellipse,
    "paper_dynamic": paper_dynamic,
    **WEBOTS_PRESETS,
}


OPEN_GRID_PATTERN = r"open_([0-9]+)x([0-9]+)_r([0-9]+)"


def open_grid(height: int, width: int, n_robots: int) -> Scenario:
    """``open_<H>x<W>_r<N>``: an obstacle-free ``H x W`` grid with one group of ``N`` robots.

    Used for scaling measurements. Robots start in the top rows, evenly spread with at
    least one free cell between neighbours (at most ``width // 2`` per row), and their nests
    mirror the starts in the bottom rows.
    """
    from cellular_ants_env.core.scenario import MAX_ROBOTS, MAX_SIDE
    from cellular_ants_env.errors import check_int

    check_int("open grid height", height, minimum=1, maximum=MAX_SIDE)  # before anything is allocated
    check_int("open grid width", width, minimum=1, maximum=MAX_SIDE)
    check_int("open grid robots", n_robots, minimum=1, maximum=MAX_ROBOTS)
    per_row = max(1, min(n_robots, width // 2))
    rows = -(-n_robots // per_row)
    if 2 * rows >= height:
        raise ValueError(
            f"open grid {height} x {width} cannot hold {n_robots} robots: they need {rows} start rows "
            f"and {rows} nest rows (at most {width // 2} robots per row); allowed: 2 * rows < height"
        )
    cols = np.linspace(0, width - 1, per_row).round().astype(int).tolist()
    cells = [(r, c) for r in range(rows) for c in cols][:n_robots]
    starts = tuple(cells)
    nests = (tuple((height - 1 - r, c) for r, c in cells),)
    return Scenario(
        name=f"open_{height}x{width}_r{n_robots}",
        height=height,
        width=width,
        starts=starts,
        nests=nests,
        max_steps=2 * height,
        description=f"An empty {height} x {width} grid crossed by one group of {n_robots} robots.",
    )
