"""Named scenarios of the paper's Webots experiment (Sect. 9.4.2), for the physics backend.

The chapter gives the setting: ten modified e-puck robots in two subgroups of five in a
straight line, cells of 2 cm, 140 cm to travel (a 70 x 70 lattice), a rectangular, a
circular and moving obstacles. The rest is ours: starts in row 2 (the body, 3.7 cells wide,
clears the wall) at columns 7, 21, 35, 49, 63, i.e. a formation spacing of 14 cells (28 cm,
20 cm between bodies: a robot bypassing an obstacle on its neighbour's side still passes
beside it without touching);
group 0's nests in row 67 and group 1's six cells behind, in row 61 (bodies on neighbouring
nests keep 4.6 cm apart); group 1 released 40 steps after group 0 (the 2-D CA's 25 steps on 21
rows would let it catch up with group 0 on the longer lattice, and bodies 3.7 cells wide cannot
pass each other the way cells do); 200 steps.
"""

from __future__ import annotations

from cellular_ants_env.core.geometry import Ellipse, MovingObstacle, Rect
from cellular_ants_env.core.scenario import Scenario

WEBOTS_SIZE = 70
WEBOTS_COLUMNS = (7, 21, 35, 49, 63)
WEBOTS_STARTS = tuple((2, c) for c in WEBOTS_COLUMNS)
WEBOTS_NESTS = (tuple((67, c) for c in WEBOTS_COLUMNS), tuple((61, c) for c in WEBOTS_COLUMNS))
WEBOTS_MAX_STEPS = 200
WEBOTS_RELEASE = 40


def webots_scenario(name: str, description: str, **shapes: object) -> Scenario:
    """A scenario on the Webots lattice and team with the given obstacle fields."""
    return Scenario(
        name=name,
        height=WEBOTS_SIZE,
        width=WEBOTS_SIZE,
        starts=WEBOTS_STARTS,
        nests=WEBOTS_NESTS,
        max_steps=WEBOTS_MAX_STEPS,
        release_interval=WEBOTS_RELEASE,
        description=description,
        **shapes,  # type: ignore[arg-type]
    )


def webots_rect() -> Scenario:
    """A rectangular obstacle (66 x 16 cm) across the lines of slots 1, 2 and 3."""
    return webots_scenario(
        "webots_rect",
        "The paper's Webots setting (70 x 70 cells of 2 cm, two subgroups of five e-pucks) with a "
        "rectangular obstacle across the lines of slots 1, 2 and 3.",
        obstacles=(Rect(30, 19, 8, 33),),
    )


def webots_circle() -> Scenario:
    """A circular obstacle (26 cm across) on the line of the centre slot."""
    return webots_scenario(
        "webots_circle",
        "The paper's Webots setting with a circular obstacle on the line of the centre slot.",
        obstacles=(Ellipse(35.0, 35.0, 6.0, 6.0),),
    )


def webots_dynamic() -> Scenario:
    """A static rectangle and two boxes sweeping across the lines of slots 3 and 1."""
    return webots_scenario(
        "webots_dynamic",
        "The paper's Webots setting with a static rectangle on the lines of slots 1 and 2 and two "
        "moving boxes (8 x 8 cm) sweeping 16 cm back and forth across the lines of slots 3 and 1, "
        "one cell (2 cm) every two steps.",
        obstacles=(Rect(22, 16, 8, 24),),
        moving_obstacles=(
            MovingObstacle(Rect(40, 44, 4, 4), waypoints=((0, 8),), period=2, mode="bounce"),
            MovingObstacle(Rect(52, 16, 4, 4), waypoints=((0, 8),), period=2, mode="bounce"),
        ),
    )


WEBOTS_PRESETS = {
    "webots_rect": webots_rect,
    "webots_circle": webots_circle,
    "webots_dynamic": webots_dynamic,
}
