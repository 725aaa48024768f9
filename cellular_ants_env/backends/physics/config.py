"""Options of the physics backend: a frozen dataclass validated on construction (no pymunk)."""

from __future__ import annotations

import math
from dataclasses import dataclass

from cellular_ants_env.errors import check_flag, check_float

#: Upper bounds of the physics options: a cell of a metre, a CA step of a minute, the drive
#: controller at least ten times a second (the e-puck's Webots controllers run every 32 ms).
MAX_CELL_MM = 1000.0
MAX_STEP_SECONDS = 60.0
MAX_CONTROL_PERIOD = 0.1


def _bounded(name: str, value: object, minimum: float, maximum: float) -> float:
    number = check_float(name, value, minimum=minimum)
    if number > maximum:
        raise ValueError(f"{name} must be <= {maximum:g}, got {number:g} (allowed: {minimum:g}..{maximum:g})")
    return number


@dataclass(frozen=True)
class PhysicsConfig:
    """Options of the physics backend (e-puck bodies in pymunk; lengths in mm, times in s).

    Attributes:
        cell_mm: cell length (at least 10 mm); ``None`` picks 20 mm (the paper's Webots lattice) unless the
            scenario's starts or nests are too close for bodies of 74 mm, then the smallest
            length that keeps ``body_gap_mm`` between them (e.g. 78 mm for the 2-D presets,
            whose two subgroups' nests lie one row apart).
        dt: physics substep.
        control_period: the drive controller reads the pose and sets the wheel speeds this
            often (rounded to whole substeps; the e-puck's Webots controllers run every 32 ms).
        step_seconds: simulated time of one CA step (the move's timeout): a robot that has
            not reached its target by then takes the cell under its centre; ``None`` is
            enough for a 90 degree turn and a diagonal move at full speed, at least 1 s
            (1 s for cells of 20 mm, 1.5 s for 78 mm).
        ir_noise: Gaussian noise on the IR readings with the e-puck table's relative std.
        ground_noise: the same for the ground sensors.
        ir_threshold_mm: a Moore cell is an obstacle when the kernel-weighted IR value
            exceeds the reading of a flat surface this far from the body, or when the body
            moved one cell toward it, this far, would touch what a ray saw; ``None`` is
            ``min(cell length, 50 mm)``.
        robot_threshold_mm: the same for other robots (two cell lengths by default, since
            both robots may move a cell in one step); ``None`` is ``min(2 * cell, 50 mm)``.
        body_gap_mm: clearance that moving obstacles and releases keep from bodies.
        sensor_truth: compute the true Moore states (a swept-body test per direction) every
            step for ``infos`` and the sensor error rate.
        render_rays: draw the IR rays in ``rgb_array`` frames.
    """

    cell_mm: float | None = None
    dt: float = 0.01
    control_period: float = 0.03
    step_seconds: float | None = None
    ir_noise: bool = True
    ground_noise: bool = True
    ir_threshold_mm: float | None = None
    robot_threshold_mm: float | None = None
    body_gap_mm: float = 4.0
    sensor_truth: bool = True
    render_rays: bool = False

    def __post_init__(self) -> None:
        if self.cell_mm is not None:
            object.__setattr__(self, "cell_mm", _bounded("physics.cell_mm", self.cell_mm, 10.0, MAX_CELL_MM))
        for name in ("ir_threshold_mm", "robot_threshold_mm"):
            value = getattr(self, name)
            if value is not None:
                object.__setattr__(self, name, check_float(f"physics.{name}", value, minimum=1.0))
        object.__setattr__(self, "dt", check_float("physics.dt", self.dt, minimum=1e-4))
        if self.dt > 0.05:
            raise ValueError(f"physics.dt must be <= 0.05 s for a stable drive, got {self.dt}")
        period = _bounded("physics.control_period", self.control_period, self.dt, MAX_CONTROL_PERIOD)
        object.__setattr__(self, "control_period", period)
        if self.step_seconds is not None:
            seconds = _bounded("physics.step_seconds", self.step_seconds, self.dt, MAX_STEP_SECONDS)
            object.__setattr__(self, "step_seconds", seconds)
        object.__setattr__(self, "body_gap_mm", check_float("physics.body_gap_mm", self.body_gap_mm, minimum=0.0))
        for name in ("ir_noise", "ground_noise", "sensor_truth", "render_rays"):
            object.__setattr__(self, name, check_flag(f"physics.{name}", getattr(self, name)))

    def seconds_per_step(self, cell_mm: float) -> float:
        """Simulated seconds of one CA step on cells of ``cell_mm``."""
        if self.step_seconds is not None:
            return self.step_seconds
        # a quarter turn in place (0.33 s) and a diagonal cell at the e-puck's top speed, with margin
        needed = 0.6 + math.sqrt(2.0) * cell_mm / 125.6
        return max(1.0, math.ceil(10 * needed) / 10)

    def substeps(self, cell_mm: float) -> int:
        """Physics substeps per CA step on cells of ``cell_mm``."""
        return max(1, round(self.seconds_per_step(cell_mm) / self.dt))
