"""Environment configuration: frozen dataclasses validated on construction (the env's options,
the reward weights, each backend's options) and the registry of backends by name, each entry
naming its implementation and its options dataclass (no simulation code: an implementation is
imported only when a backend is made, by :func:`cellular_ants_env.backends.make_backend`)."""

from __future__ import annotations

import math
from dataclasses import dataclass, field, fields
from typing import Any, Final, Literal, TypeVar

from cellular_ants_env.core.scenario import MAX_SIDE, MAX_STEPS
from cellular_ants_env.errors import check_choice, check_flag, check_float, check_int, check_positive_float

T = TypeVar("T")


#: Upper bounds of the physics options: a cell of a metre, a CA step of a minute, the drive
#: controller at least ten times a second (the e-puck's Webots controllers run every 32 ms).
MAX_CELL_MM = 1000.0
MAX_STEP_SECONDS = 60.0
MAX_CONTROL_PERIOD = 0.1
#: Longest IR detection threshold (mm): beyond the e-puck's IR range every reading is the same.
MAX_IR_THRESHOLD_MM = 200.0
#: Largest clearance bodies keep from moving obstacles and releases (mm; a body is 74 mm wide).
MAX_BODY_GAP_MM = 100.0
#: Most physics substeps one CA step may take (``step_seconds / dt``): 20,000 substeps of a few
#: bodies already take seconds per step.
MAX_SUBSTEPS = 20_000


def _bounded(name: str, value: object, minimum: float, maximum: float) -> float:
    number = check_float(name, value, minimum=minimum)
    if number > maximum:
        raise ValueError(f"{name} must be <= {maximum:g}, got {number:g} (allowed: {minimum:g}..{maximum:g})")
    return number


#: The physics backend's drive models (``PhysicsOptions.drive``).
DRIVES: Final[tuple[str, ...]] = ("dynamic", "kinematic")


@dataclass(frozen=True)
class PhysicsOptions:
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
        drive: ``"dynamic"`` (the default: each body is pulled by a kinematic control body through
            a pivot and a gear joint of the e-puck's traction and torque, so a push slows it) or
            ``"kinematic"`` (the wheel speeds set each body's velocity directly at every control
            update, as Webots' 2-D kinematic mode does: no joints, unlimited traction; contacts
            still stop bodies between updates). A modelling choice, see the physics page.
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
    drive: str = "dynamic"

    def __post_init__(self) -> None:
        if self.cell_mm is not None:
            object.__setattr__(self, "cell_mm", _bounded("physics.cell_mm", self.cell_mm, 10.0, MAX_CELL_MM))
        for name in ("ir_threshold_mm", "robot_threshold_mm"):
            value = getattr(self, name)
            if value is not None:
                object.__setattr__(self, name, _bounded(f"physics.{name}", value, 1.0, MAX_IR_THRESHOLD_MM))
        object.__setattr__(self, "dt", check_float("physics.dt", self.dt, minimum=1e-4))
        if self.dt > 0.05:
            raise ValueError(f"physics.dt must be <= 0.05 s for a stable drive, got {self.dt}")
        period = _bounded("physics.control_period", self.control_period, self.dt, MAX_CONTROL_PERIOD)
        object.__setattr__(self, "control_period", period)
        if self.step_seconds is not None:
            seconds = _bounded("physics.step_seconds", self.step_seconds, self.dt, MAX_STEP_SECONDS)
            object.__setattr__(self, "step_seconds", seconds)
        object.__setattr__(self, "body_gap_mm", _bounded("physics.body_gap_mm", self.body_gap_mm, 0.0, MAX_BODY_GAP_MM))
        if self.step_seconds is not None:
            self.substeps(MAX_CELL_MM)  # a set step length: its substeps are known now
        for name in ("ir_noise", "ground_noise", "sensor_truth", "render_rays"):
            object.__setattr__(self, name, check_flag(f"physics.{name}", getattr(self, name)))
        check_choice("physics.drive", self.drive, DRIVES)

    def seconds_per_step(self, cell_mm: float) -> float:
        """Simulated seconds of one CA step on cells of ``cell_mm``."""
        if self.step_seconds is not None:
            return self.step_seconds
        # a quarter turn in place (0.33 s) and a diagonal cell at the e-puck's top speed, with margin
        needed = 0.6 + math.sqrt(2.0) * cell_mm / 125.6
        return max(1.0, math.ceil(10 * needed) / 10)

    def substeps(self, cell_mm: float) -> int:
        """Physics substeps per CA step on cells of ``cell_mm``; ``ValueError`` beyond
        ``MAX_SUBSTEPS`` (naming ``dt`` and ``step_seconds``)."""
        seconds = self.seconds_per_step(cell_mm)
        count = max(1, round(seconds / self.dt))
        if count > MAX_SUBSTEPS:
            raise ValueError(
                f"physics.step_seconds / physics.dt = {seconds:g} / {self.dt:g} = {count:,} substeps per CA step"
                f"{'' if self.step_seconds is not None else f' (cells of {cell_mm:g} mm)'}; at most {MAX_SUBSTEPS:,}: "
                "raise dt or shorten step_seconds"
            )
        return count


@dataclass(frozen=True)
class RewardWeights:
    """Weights of the per-robot reward terms (all magnitudes, ``>= 0``).

    ``reward = progress * (geodesic steps to the nest gained this step)
    - collision * (1 if the robot's move did not happen)
    - formation * (mean |remaining distance - neighbour's remaining distance|)
    + arrival * (1 on the step the robot reaches its nest)
    - step * (1 for every step the robot is on the grid and not yet arrived)``.
    Waiting and arrived robots get 0.
    """

    progress: float = 1.0
    collision: float = 0.5
    formation: float = 0.05
    arrival: float = 5.0
    step: float = 0.01

    def __post_init__(self) -> None:
        for f in fields(self):
            object.__setattr__(self, f.name, check_float(f"rewards.{f.name}", getattr(self, f.name), minimum=0.0))


#: How the grid backend computes a step (``GridOptions.kernels``).
KERNELS: tuple[str, ...] = ("auto", "numba", "numpy")


@dataclass(frozen=True)
class GridOptions:
    """Options of the grid backend.

    Attributes:
        kernels: how a step is computed: ``"auto"`` (the default: the compiled kernel when
            numba is installed, the ``fast`` extra, else numpy), ``"numba"`` (the compiled
            kernel, an error without numba) or ``"numpy"``. Both give the same results to the
            bit (``cellular_ants_env.backends.grid.kernel``); only the speed differs.
    """

    kernels: Literal["auto", "numba", "numpy"] = "auto"

    def __post_init__(self) -> None:
        check_choice("kernels", self.kernels, KERNELS)
        if self.kernels == "numba":
            from cellular_ants_env.core.jit import AVAILABLE

            if not AVAILABLE:
                raise ValueError(
                    "kernels='numba' needs numba: pip install 'cellular-ants-env[fast]'; "
                    "allowed without it: 'auto', 'numpy'"
                )


#: The options of one backend (the dataclass its registry entry names).
BackendOptions = GridOptions | PhysicsOptions
#: The name ``PhysicsOptions`` had before env v4 (kept so that old imports keep working).
PhysicsConfig = PhysicsOptions


@dataclass(frozen=True)
class BackendEntry:
    """A registered backend: its implementation (``"module:Class"``, imported when one is made)
    and the frozen dataclass of its options."""

    implementation: str
    options: type[GridOptions] | type[PhysicsOptions]


#: Backend name -> its registry entry. A new backend is a package under ``backends/``, its
#: options dataclass here, and one line below.
BACKENDS: Final[dict[str, BackendEntry]] = {
    "grid": BackendEntry("cellular_ants_env.backends.grid.backend:GridBackend", GridOptions),
    "physics": BackendEntry("cellular_ants_env.backends.physics.backend:PhysicsBackend", PhysicsOptions),
}
#: The backend names, in registry order.
BACKEND_NAMES: Final[tuple[str, ...]] = tuple(BACKENDS)
#: Every backend's options dataclass.
OPTION_TYPES: Final[tuple[type, ...]] = tuple(entry.options for entry in BACKENDS.values())
#: What happens to a robot that reaches its nest (``EnvConfig.on_arrival``).
ON_ARRIVAL: tuple[str, ...] = ("stay", "leave")
#: How the PettingZoo envs give each robot its observation (``EnvConfig.observation_format``).
OBSERVATION_FORMATS: tuple[str, ...] = ("box", "dict")
#: What the PettingZoo envs' ``state()`` returns (``EnvConfig.state_format``).
STATE_FORMATS: tuple[str, ...] = ("codes", "global")
#: How the PettingZoo envs hand out each robot's info dict (``EnvConfig.infos``).
INFO_MODES: tuple[str, ...] = ("fresh", "in_place")


@dataclass(frozen=True)
class EnvConfig:
    """Options of the environment that are not part of the scenario.

    Attributes:
        max_cycles: steps before truncation; ``None`` takes the scenario's ``max_steps``.
        radio_range: Chebyshev range in cells within which a robot hears its formation
            neighbours; ``None`` is unlimited (as in the paper's Webots runs).
        rewards: reward weights.
        progress: distance behind the progress reward: ``"geodesic"`` (steps around the
            static obstacles), ``"chebyshev"`` (steps on an empty grid), or ``"auto"``:
            geodesic while ``robots x cells`` fits ``GEODESIC_CELL_BUDGET`` (2**22), else
            Chebyshev (per-nest fields for 1000 robots on 256 x 256 would take 260 MB).
        backend: the registered backend (``BACKENDS``) that steps the env: ``"grid"`` (the CA,
            the default) or ``"physics"`` (e-puck bodies in pymunk).
        options: the backend's options: its registry entry's dataclass (``GridOptions``,
            ``PhysicsOptions``), a dict of its fields, or ``None`` for the defaults.
        slot_swaps: when a robot has crossed its formation neighbour (strictly beyond it along
            the formation axis), the two exchange slots, nests and slot starts, as in the paper's
            formation control; ``False`` keeps every robot's slot and nest fixed.
        corner_cutting: on the grid a diagonal move may pass between two obstacle cells that
            touch at a corner (``True``, the default, as in v0 and v1: only the target cell
            matters); ``False`` refuses such a move (a collision), as a body cannot pass there, and
            measures the geodesic progress and checks every nest's reachability without it (a map
            that needs a squeeze is refused at reset). On the physics backend only the progress
            distance and the check change (bodies never pass there).
        on_arrival: ``"stay"`` (the default): a robot on its nest stays in ``env.agents`` until
            the episode ends, as an absorbing agent (reward 0, action ignored, not terminated
            before the end); ``"leave"``: it terminates and leaves ``env.agents`` at once.
        info_metrics: put the episode metrics in ``infos[agent]["cellular_ants"]`` on the
            episode's last step (for hand-written loops; a key that appears only at the end
            breaks libraries that fix the info keys at reset, such as TorchRL and Tianshou).
        observation_format: ``"box"`` (the default): each observation is the ``(D,)`` float32
            vector of ``ObservationLayout``; ``"dict"``: ``{"observation": that vector,
            "action_mask": (9,) int8}``, as PettingZoo's classic envs give it (the mask is the
            infos' ``action_mask``), for libraries that read masks from the observation only
            (Tianshou's ``PettingZooEnv``, PettingZoo's SB3 action-mask recipe).
        state_format: what ``state()`` returns: ``"codes"`` (the default): the ``(H, W)`` int16
            grid in the paper's cell codes (a robot hides the pheromone under it, and headings,
            slots and nests are not in it); ``"global"``: the ``(S,)`` float32 vector of
            ``layout.StateLayout`` (the step, the obstacle, robot, nest and pheromone planes, and
            each robot's cell, nest, start, heading, flags, slot and neighbours), from which every
            robot's observation on the grid backend follows (given ``radio_range``): the state a
            centralised critic reads. On the physics backend the state is the CA world's as well;
            the observations' Moore cells there come from the sensors instead.
        infos: ``"fresh"`` (the default): every step returns new info dicts, safe to keep;
            ``"in_place"``: each robot has one info dict that every step updates in place (the
            outer dict is new each step), about 130 ns a robot a step cheaper (an eighth of a step
            at 1,000 robots, nothing at 10). Under ``"in_place"`` an info is valid until the next ``step()`` or
            ``reset()``: copy it (``dict(info)``) to keep it. The dicts are replaced by new ones
            when a robot is released or arrives and at a reset; a key written into one by a
            wrapper stays until then. The values are the same in both modes.
        memory_budget: GiB the simulation's arrays may take (``backends.base.estimate_bytes``);
            a bigger scenario is refused before anything is allocated.
    """

    max_cycles: int | None = None
    radio_range: int | None = None
    rewards: RewardWeights = field(default_factory=RewardWeights)
    progress: Literal["auto", "geodesic", "chebyshev"] = "auto"
    slot_swaps: bool = True
    corner_cutting: bool = True
    backend: str = "grid"
    options: Any = None
    on_arrival: Literal["stay", "leave"] = "stay"
    info_metrics: bool = False
    observation_format: Literal["box", "dict"] = "box"
    state_format: Literal["codes", "global"] = "codes"
    infos: Literal["fresh", "in_place"] = "fresh"
    memory_budget: float = 4.0

    def __post_init__(self) -> None:
        check_choice("backend", self.backend, BACKEND_NAMES)
        kind = BACKENDS[self.backend].options
        options = kind() if self.options is None else self.options
        if isinstance(options, OPTION_TYPES) and not isinstance(options, kind):
            raise ValueError(
                f"options: a {type(options).__name__} is for another backend; backend {self.backend!r} "
                f"takes a {kind.__name__} or a dict of its fields"
            )
        object.__setattr__(self, "options", options_from("options", options, kind))
        object.__setattr__(self, "rewards", options_from("rewards", self.rewards, RewardWeights))
        if self.max_cycles is not None:
            check_int("max_cycles", self.max_cycles, minimum=1, maximum=MAX_STEPS)
        if self.radio_range is not None:
            check_int("radio_range", self.radio_range, minimum=1, maximum=MAX_SIDE)
        object.__setattr__(self, "memory_budget", check_positive_float("memory_budget", self.memory_budget))
        check_choice("progress", self.progress, ("auto", "geodesic", "chebyshev"))
        object.__setattr__(self, "slot_swaps", check_flag("slot_swaps", self.slot_swaps))
        object.__setattr__(self, "corner_cutting", check_flag("corner_cutting", self.corner_cutting))
        check_choice("on_arrival", self.on_arrival, ON_ARRIVAL)
        object.__setattr__(self, "info_metrics", check_flag("info_metrics", self.info_metrics))
        check_choice("observation_format", self.observation_format, OBSERVATION_FORMATS)
        check_choice("state_format", self.state_format, STATE_FORMATS)
        check_choice("infos", self.infos, INFO_MODES)

    def options_of(self, kind: type[T]) -> T:
        """The backend options as ``kind`` (a backend reads its own options through this)."""
        if not isinstance(self.options, kind):
            raise TypeError(f"backend {self.backend!r} has {type(self.options).__name__}, not {kind.__name__}")
        return self.options


def options_from(name: str, value: Any, kind: type[T]) -> T:
    """``value`` as the frozen dataclass ``kind`` (given as one, or as a dict of its fields)."""
    if isinstance(value, dict):
        allowed = [f.name for f in fields(kind)]  # type: ignore[arg-type]
        unknown = sorted(set(value) - set(allowed))
        if unknown:
            raise ValueError(f"{name}: unknown field(s) {', '.join(unknown)}; allowed: {', '.join(allowed)}")
        value = kind(**value)
    if not isinstance(value, kind):
        raise ValueError(f"{name} must be a {kind.__name__} or a dict of its fields, got {value!r}")
    return value


__all__ = [
    "BACKENDS",
    "BACKEND_NAMES",
    "BackendEntry",
    "BackendOptions",
    "EnvConfig",
    "GridOptions",
    "PhysicsConfig",
    "PhysicsOptions",
    "RewardWeights",
]
