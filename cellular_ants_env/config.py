"""Environment configuration: frozen dataclasses validated on construction (the physics
backend's options, ``PhysicsConfig``, live with that backend and are re-exported here)."""

from __future__ import annotations

from dataclasses import dataclass, field, fields
from typing import Any, Literal, TypeVar

from cellular_ants_env.backends.physics.config import PhysicsConfig
from cellular_ants_env.core.scenario import MAX_SIDE, MAX_STEPS
from cellular_ants_env.errors import check_choice, check_flag, check_float, check_int, check_positive_float

T = TypeVar("T")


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


#: How the grid backend computes a step (``EnvConfig.kernels``).
KERNELS: tuple[str, ...] = ("auto", "numba", "numpy")
#: What happens to a robot that reaches its nest (``EnvConfig.on_arrival``).
ON_ARRIVAL: tuple[str, ...] = ("stay", "leave")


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
        physics: options of the physics backend (``PhysicsConfig``, or a dict of its fields).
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
        memory_budget: GiB the simulation's arrays may take (``backends.base.estimate_bytes``);
            a bigger scenario is refused before anything is allocated.
        kernels: how the grid backend computes a step: ``"auto"`` (the default: the compiled
            kernel when numba is installed, the ``fast`` extra, else numpy), ``"numba"`` (the
            compiled kernel, an error without numba) or ``"numpy"``. Both give the same
            results to the bit (``cellular_ants_env.core.compiled``); only the speed differs.
    """

    max_cycles: int | None = None
    radio_range: int | None = None
    rewards: RewardWeights = field(default_factory=RewardWeights)
    progress: Literal["auto", "geodesic", "chebyshev"] = "auto"
    slot_swaps: bool = True
    corner_cutting: bool = True
    physics: PhysicsConfig = field(default_factory=PhysicsConfig)
    on_arrival: Literal["stay", "leave"] = "stay"
    info_metrics: bool = False
    memory_budget: float = 4.0
    kernels: Literal["auto", "numba", "numpy"] = "auto"

    def __post_init__(self) -> None:
        object.__setattr__(self, "physics", _options("physics", self.physics, PhysicsConfig))
        object.__setattr__(self, "rewards", _options("rewards", self.rewards, RewardWeights))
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
        check_choice("kernels", self.kernels, KERNELS)
        if self.kernels == "numba":
            from cellular_ants_env.core.compiled import AVAILABLE

            if not AVAILABLE:
                raise ValueError(
                    "kernels='numba' needs numba: pip install 'cellular-ants-env[fast]'; "
                    "allowed without it: 'auto', 'numpy'"
                )


def _options(name: str, value: Any, kind: type[T]) -> T:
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


__all__ = ["EnvConfig", "PhysicsConfig", "RewardWeights"]
