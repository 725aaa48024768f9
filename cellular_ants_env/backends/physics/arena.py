"""The pymunk arena: walls, static and moving obstacles, e-puck bodies and their drive.

Units: 1 world unit = 1 mm (so pymunk's default ``collision_slop`` of 0.1 is 0.1 mm), time
in seconds, mass in kg. Cell ``(row, col)`` covers ``[col w, (col + 1) w) x [row w, (row + 1) w)``
with ``x`` to the east and ``y`` to the south (rows grow downwards, as on the grid).

Floor friction: each robot is a dynamic circle held by a kinematic control body through a
pivot joint and a gear joint with finite forces and no positional correction (``max_bias =
0``): the robot follows the control body's velocity unless something pushes harder. The
space is built anew for every episode; the collision handlers are registered once per
space and only count contacts.
"""

from __future__ import annotations

from typing import Any, Final

import numpy as np
import numpy.typing as npt
import pymunk
import pymunk.batch as pb

from cellular_ants_env.backends.physics.epuck import MASS, RADIUS

ROBOT_TYPE: Final[int] = 1
WALL_TYPE: Final[int] = 2
MOVER_TYPE: Final[int] = 3
CAT_ROBOT: Final[int] = 0b001
CAT_WALL: Final[int] = 0b010
CAT_MOVER: Final[int] = 0b100
#: Vertices of the polygon standing for a (non-circular) ellipse.
ELLIPSE_SIDES: Final[int] = 64
#: Traction force (kg mm / s^2) and torque of the floor-friction joints.
TRACTION: Final[float] = 5e3
TORQUE: Final[float] = 5e5
VEL_FIELDS: Final = pb.BodyFields.VELOCITY | pb.BodyFields.ANGULAR_VELOCITY
ALL_FIELDS: Final = pb.BodyFields.POSITION | pb.BodyFields.ANGLE | VEL_FIELDS


def _columns() -> tuple[list[int], list[int], int, int]:
    """Columns of the batch records: (x, y, angle, vx, vy, angular) in the full layout, the
    velocity fields in the full layout, and velocity / angular offsets in the velocity layout."""
    full, vel = pb.get_body_layout(ALL_FIELDS), pb.get_body_layout(VEL_FIELDS)
    p, a = full[pb.BodyFields.POSITION][0], full[pb.BodyFields.ANGLE][0]
    v, w = full[pb.BodyFields.VELOCITY][0], full[pb.BodyFields.ANGULAR_VELOCITY][0]
    order = sorted([(vel[pb.BodyFields.VELOCITY][0], [v, v + 1]), (vel[pb.BodyFields.ANGULAR_VELOCITY][0], [w])])
    vel_columns = [c for _, cols in order for c in cols]
    return (
        [p, p + 1, a, v, v + 1, w],
        vel_columns,
        vel[pb.BodyFields.VELOCITY][0],
        vel[pb.BodyFields.ANGULAR_VELOCITY][0],
    )


POSE_COLUMNS, VEL_COLUMNS, VEL_AT, ANG_AT = _columns()

FloatArr = npt.NDArray[np.float64]


def row_runs(mask: npt.NDArray[np.bool_]) -> list[tuple[int, int, int]]:
    """``(row, first col, last col + 1)`` of every horizontal run of ``True`` cells."""
    runs: list[tuple[int, int, int]] = []
    for r in range(mask.shape[0]):
        padded = np.concatenate([[False], mask[r], [False]])
        edges = np.flatnonzero(padded[1:] != padded[:-1])
        runs.extend((r, int(a), int(b)) for a, b in zip(edges[::2], edges[1::2]))
    return runs


class Arena:
    """One episode's pymunk space.

    Args:
        static_mask: ``(H, W)`` static obstacle cells built as boxes (rectangles, cells).
        movers: per moving obstacle, its track offsets ``(T, 2)`` and footprint ``(H, W)`` at
            track position 0.
        n_robots: bodies to create (added to the space when released).
        cell: cell length in mm.
        ellipses: ``(E, 4)`` static ellipses ``(x, y, semi-axis x, semi-axis y)`` in mm: a
            circle when the semi-axes are equal, else a convex polygon of ``ELLIPSE_SIDES``
            vertices on the ellipse.
    """

    def __init__(
        self,
        static_mask: npt.NDArray[np.bool_],
        movers: list[tuple[npt.NDArray[np.int64], npt.NDArray[np.bool_]]],
        n_robots: int,
        cell: float,
        ellipses: FloatArr | None = None,
        drive: str = "dynamic",
    ) -> None:
        self.cell = cell
        #: ``"dynamic"``: each body follows a kinematic control body through a pivot and a gear
        #: joint (the e-puck's traction and torque); ``"kinematic"``: no joints, the drive sets
        #: the body's own velocity (``drive_inside``).
        self.drive = drive
        self.height, self.width = static_mask.shape
        space = self.space = pymunk.Space()
        space.iterations = 10
        self._build_walls(static_mask)
        self._build_ellipses(np.zeros((0, 4)) if ellipses is None else ellipses)
        self.tracks = [track for track, _ in movers]
        self.mover_bodies = [self._build_mover(footprint) for _, footprint in movers]
        self.robots: list[pymunk.Body] = []
        self.controls: list[pymunk.Body] = []
        self._robot_parts: list[tuple[Any, ...]] = []
        for i in range(n_robots):
            body = pymunk.Body(MASS, pymunk.moment_for_circle(MASS, 0, RADIUS))
            shape = pymunk.Circle(body, RADIUS)
            shape.friction, shape.elasticity = 0.5, 0.0
            shape.collision_type = ROBOT_TYPE
            shape.filter = pymunk.ShapeFilter(group=i + 1, categories=CAT_ROBOT)
            self.robots.append(body)
            if drive == "kinematic":  # the drive sets the body's velocity itself
                self.controls.append(body)
                self._robot_parts.append((body, shape))
                continue
            control = pymunk.Body(body_type=pymunk.Body.KINEMATIC)
            pivot = pymunk.PivotJoint(control, body, (0, 0), (0, 0))
            gear = pymunk.GearJoint(control, body, 0.0, 1.0)
            for joint, force in ((pivot, TRACTION), (gear, TORQUE)):
                joint.max_bias, joint.max_force = 0.0, force
            self.controls.append(control)
            self._robot_parts.append((body, shape, control, pivot, gear))
        self.shape_robot = {parts[1]: i for i, parts in enumerate(self._robot_parts)}
        self.in_space = np.zeros(n_robots, dtype=bool)
        self.contacts: list[tuple[int, int]] = []  # (robot, other robot or -1 for an obstacle)
        self._register_handlers()
        self._buffer = pb.Buffer()
        self._update = pb.Buffer()
        self._velocity_records = np.zeros((0, 3))
        self._rows: npt.NDArray[np.int64] | None = None

    # ------------------------------------------------------------------ building
    def _build_walls(self, static_mask: npt.NDArray[np.bool_]) -> None:
        w, body = self.cell, self.space.static_body
        width, height, thick = self.width * w, self.height * w, 10 * w
        boxes = [
            (-thick, -thick, width + thick, 0.0),
            (-thick, height, width + thick, height + thick),
            (-thick, 0.0, 0.0, height),
            (width, 0.0, width + thick, height),
        ]
        boxes += [(a * w, r * w, b * w, (r + 1) * w) for r, a, b in row_runs(static_mask)]
        for x0, y0, x1, y1 in boxes:
            shape = pymunk.Poly(body, [(x0, y0), (x1, y0), (x1, y1), (x0, y1)])
            shape.friction, shape.elasticity = 0.5, 0.0
            shape.collision_type = WALL_TYPE
            shape.filter = pymunk.ShapeFilter(categories=CAT_WALL)
            self.space.add(shape)

    def _build_ellipses(self, ellipses: FloatArr) -> None:
        body = self.space.static_body
        for x, y, sx, sy in ellipses.tolist():
            shape: pymunk.Shape
            if sx == sy:
                shape = pymunk.Circle(body, sx, (x, y))
            else:
                theta = 2 * np.pi * np.arange(ELLIPSE_SIDES) / ELLIPSE_SIDES
                shape = pymunk.Poly(
                    body, list(zip((x + sx * np.cos(theta)).tolist(), (y + sy * np.sin(theta)).tolist()))
                )
            shape.friction, shape.elasticity = 0.5, 0.0
            shape.collision_type = WALL_TYPE
            shape.filter = pymunk.ShapeFilter(categories=CAT_WALL)
            self.space.add(shape)

    def _build_mover(self, footprint: npt.NDArray[np.bool_]) -> pymunk.Body:
        w = self.cell
        body = pymunk.Body(body_type=pymunk.Body.KINEMATIC)
        shapes = []
        for r, a, b in row_runs(footprint):
            shape = pymunk.Poly(body, [(a * w, r * w), (b * w, r * w), (b * w, (r + 1) * w), (a * w, (r + 1) * w)])
            shape.friction, shape.elasticity = 0.5, 0.0
            shape.collision_type = MOVER_TYPE
            shape.filter = pymunk.ShapeFilter(categories=CAT_MOVER)
            shapes.append(shape)
        self.space.add(body, *shapes)
        return body

    def _register_handlers(self) -> None:
        """Once per space: count the first contact of every robot-obstacle and robot-robot pair."""

        def obstacle_begin(arbiter: pymunk.Arbiter, space: pymunk.Space, data: Any) -> None:
            for shape in arbiter.shapes:
                robot = self.shape_robot.get(shape)
                if robot is not None:
                    self.contacts.append((robot, -1))

        def robot_begin(arbiter: pymunk.Arbiter, space: pymunk.Space, data: Any) -> None:
            a, b = (self.shape_robot[s] for s in arbiter.shapes)
            self.contacts.append((min(a, b), max(a, b)))

        self.space.on_collision(ROBOT_TYPE, WALL_TYPE, begin=obstacle_begin)
        self.space.on_collision(ROBOT_TYPE, MOVER_TYPE, begin=obstacle_begin)
        self.space.on_collision(ROBOT_TYPE, ROBOT_TYPE, begin=robot_begin)

    # ------------------------------------------------------------------ robots
    def add_robots(self, robots: npt.NDArray[np.int64], points: FloatArr, angles: FloatArr) -> None:
        """Put robots ``robots`` (not in the space yet) at ``points`` ``(K, 2)`` mm, ``angles``."""
        for i, (x, y), angle in zip(robots.tolist(), points.tolist(), angles.tolist()):
            parts = self._robot_parts[i]
            for body in (parts[0], *parts[2:3]):  # the robot's body, and its control body with the dynamic drive
                body.position = (x, y)
                body.angle = angle
            self.space.add(*parts)
            self.in_space[i] = True
        self._rows = None

    def _body_rows(self) -> npt.NDArray[np.int64]:
        """Rows of the batch buffer that hold each robot body and its control body ``(2, N)``
        (-1 for robots not in the space)."""
        if self._rows is None:
            self._buffer.clear()
            pb.get_space_bodies(self.space, pb.BodyFields.BODY_ID, self._buffer)
            ids = np.frombuffer(self._buffer.int_buf(), dtype=np.uintp)
            where = {int(v): k for k, v in enumerate(ids.tolist())}
            self._rows = np.array(
                [[where.get(b.id, -1) for b in self.robots], [where.get(c.id, -1) for c in self.controls]],
                dtype=np.int64,
            )
            self._n_bodies = len(ids)
            inside = self._rows[0] >= 0
            self._robots_inside = np.flatnonzero(inside)  # robot indices in the space
            self._robot_rows = self._rows[0, inside]  # their bodies' record rows
            self._control_rows = self._rows[1, inside]  # their control bodies' record rows
        return self._rows

    def read(self) -> FloatArr:
        """``(N, 6)`` x, y (mm), angle, vx, vy (mm/s) and angular velocity of every robot
        body (NaN for robots not in the space); keeps the space's velocity records for
        :meth:`drive_inside`."""
        inside = self.read_inside()
        out = np.full((len(self.robots), 6), np.nan)
        out[self._robots_inside] = inside
        return out

    def read_inside(self) -> FloatArr:
        """``(K, 6)`` the state of the robots in the space only (``inside`` order), as :meth:`read`."""
        self._body_rows()
        self._buffer.clear()
        pb.get_space_bodies(self.space, ALL_FIELDS, self._buffer)
        data = np.frombuffer(self._buffer.float_buf(), dtype=np.float64).reshape(self._n_bodies, -1)
        self._velocity_records = np.ascontiguousarray(data[:, VEL_COLUMNS])  # (bodies, 3), velocity layout
        return data[self._robot_rows[:, None], POSE_COLUMNS]

    @property
    def inside(self) -> npt.NDArray[np.int64]:
        """Indices of the robots in the space, in the order of :meth:`read_inside`."""
        self._body_rows()
        return self._robots_inside

    def drive_inside(self, vx: FloatArr, vy: FloatArr, angular: FloatArr) -> None:
        """Set the control bodies' velocities (mm/s) and angular velocities of the robots in
        the space (with the kinematic drive, the robot bodies' own), ``(K,)`` arrays in
        ``inside`` order; other bodies keep the velocities of the last read."""
        records = self._velocity_records
        target = self._control_rows
        records[target, VEL_AT] = vx
        records[target, VEL_AT + 1] = vy
        records[target, ANG_AT] = angular
        self._update.set_float_buf(records)
        pb.set_space_bodies(self.space, VEL_FIELDS, self._update)

    # ------------------------------------------------------------------ movers
    def move_movers(self, phase_from: npt.NDArray[np.int64], phase_to: npt.NDArray[np.int64], seconds: float) -> None:
        """Place every moving obstacle at ``phase_from`` and give it the velocity that takes it
        to ``phase_to`` in ``seconds``."""
        for body, track, a, b in zip(self.mover_bodies, self.tracks, phase_from.tolist(), phase_to.tolist()):
            start, end = track[a][::-1] * self.cell, track[b][::-1] * self.cell  # (d_row, d_col) -> (x, y)
            body.position = tuple(start.tolist())
            body.velocity = tuple(((end - start) / seconds).tolist())
            self.space.reindex_shapes_for_body(body)

    def settle_movers(self, phase: npt.NDArray[np.int64]) -> None:
        """Put every moving obstacle exactly at ``phase`` and stop it."""
        for body, track, p in zip(self.mover_bodies, self.tracks, phase.tolist()):
            body.position = tuple((track[p][::-1] * self.cell).tolist())
            body.velocity = (0.0, 0.0)
            self.space.reindex_shapes_for_body(body)

    # ------------------------------------------------------------------ stepping
    def step(self, dt: float) -> None:
        self.space.step(dt)

    def counts(self) -> dict[str, int]:
        """Bodies, shapes, constraints and handler registrations (for leak checks)."""
        return {
            "bodies": len(self.space.bodies),
            "shapes": len(self.space.shapes),
            "constraints": len(self.space.constraints),
        }
