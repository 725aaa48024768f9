"""Simulation backends: the ``Backend`` protocol and the registry of backends by name.

A backend steps ``B`` environments of one size over integer agent indices: it owns its state
(the CA world, for the two backends here: the single source of truth observations are built
from), builds the observations, scores each step and keeps each episode's metrics. The env
layer (:mod:`cellular_ants_env.env`) talks to a backend through this protocol alone (it never
sees a ``World``: what it needs of the robots comes as :class:`RobotFacts`), so a new backend
is a new package under ``backends/``, an options dataclass and one line in ``BACKENDS``
(:mod:`cellular_ants_env.config`, where each entry names its implementation and its options):

* ``"grid"`` (:mod:`cellular_ants_env.backends.grid`): the paper's cellular automaton, any batch size;
* ``"physics"`` (:mod:`cellular_ants_env.backends.physics`): e-puck bodies in pymunk with
  simulated IR and ground sensors, one environment per backend.

Backends are imported only when one is made, so the physics backend loads pymunk only when asked for.
"""

from __future__ import annotations

import importlib
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any, ClassVar, Protocol

import numpy as np
import numpy.typing as npt

from cellular_ants_env.config import BACKEND_NAMES, BACKENDS
from cellular_ants_env.errors import check_choice

if TYPE_CHECKING:
    from cellular_ants_env.config import EnvConfig
    from cellular_ants_env.core.scenario import Scenario
    from cellular_ants_env.layout import ObservationLayout, StateLayout


@dataclass(slots=True)
class StepResult:
    """Per-robot arrays ``(B, N)`` from one step (``truncated`` and ``done`` are ``(B,)``)."""

    observations: npt.NDArray[np.float32]  # (B, N, D)
    rewards: npt.NDArray[np.float64]
    terminated: npt.NDArray[np.bool_]  # arrived this step
    truncated: npt.NDArray[np.bool_]
    done: npt.NDArray[np.bool_]  # (B,) all arrived or truncated
    collided: npt.NDArray[np.bool_]
    #: (B, N) action masks of the new observations as bits (``layout.mask_bits``) when the
    #: backend computed them, else None and the env computes them (``ObservationLayout.action_masks``)
    action_mask_bits: npt.NDArray[np.int64] | None = None
    #: whether any robot arrived this step (False: ``terminated`` is all False, and may be a shared array)
    any_arrival: bool = True


@dataclass(frozen=True, slots=True)
class RobotFacts:
    """What the env layer reads of environment ``b``'s robots ``(N,)``, as the backend's own
    arrays (views: read-only use, valid until the next step or reset).

    Cells are numbered row-major over the grid padded by its one-cell frame
    (``(row + 1) * (width + 2) + col + 1``); a waiting robot stands on its start cell.
    """

    cell: npt.NDArray[np.int64]  # the robot's cell
    nest: npt.NDArray[np.int64]  # its current nest's cell (a slot swap changes it)
    group: npt.NDArray[np.int64]
    slot: npt.NDArray[np.int64]
    status: npt.NDArray[np.int8]  # types.WAITING, ACTIVE or ARRIVED
    arrival_step: npt.NDArray[np.int64]  # -1 until it arrives
    robot_rc: npt.NDArray[np.int64]  # (N, 2) its (row, col)
    nest_rc: npt.NDArray[np.int64]  # (N, 2) its nest's (row, col)
    neighbour: npt.NDArray[np.int64]  # (N, 2) its left and right formation neighbour, -1 none


class Backend(Protocol):
    """What the env layer needs of a backend (``B`` environments, ``N`` robots each).

    Attributes:
        name: the registry name.
        batched: whether one backend can hold more than one environment (``B > 1``).
        metric_names: the keys of :meth:`episode_metrics`.
        info_keys: the keys :meth:`extra_infos` adds to every agent's info.
        layout: the observation layout.
        state_layout: the layout of :meth:`global_states`.
        max_cycles: ``(B,)`` steps before each environment's episode is truncated.
    """

    name: ClassVar[str]
    batched: ClassVar[bool]
    metric_names: tuple[str, ...]
    info_keys: tuple[str, ...]
    layout: ObservationLayout
    state_layout: StateLayout
    max_cycles: npt.NDArray[np.int64]

    @property
    def batch(self) -> int: ...

    @property
    def n_robots(self) -> int: ...

    def reseed(self, rng: np.random.Generator) -> None:
        """Draw the backend's own randomness (e.g. sensor noise) for the next episodes from ``rng``."""
        ...

    def reset(self, scenarios: list[Scenario]) -> npt.NDArray[np.float32]:
        """Lay out ``scenarios`` (one per environment); the first observations ``(B, N, D)``."""
        ...

    def reset_envs(self, envs: list[int], scenarios: list[Scenario]) -> npt.NDArray[np.float32]:
        """New episodes in environments ``envs`` only; all observations ``(B, N, D)``."""
        ...

    def step(self, actions: npt.NDArray[np.int64]) -> StepResult:
        """One step of every environment with validated ``(B, N)`` actions in 0..8."""
        ...

    def done(self) -> npt.NDArray[np.bool_]:
        """``(B,)`` whether each episode is over."""
        ...

    def state(self, b: int = 0) -> npt.NDArray[np.int16]:
        """``(H, W)`` grid of environment ``b`` in the paper's cell codes."""
        ...

    def global_states(self) -> npt.NDArray[np.float32]:
        """``(B, S)``: every environment as the float32 vector of ``state_layout``, everything
        its robots' observations are made of on the grid."""
        ...

    def shape(self) -> dict[str, int]:
        """The scenario fields that size the backend's arrays (``core.world.SHAPE_FIELDS``): a
        scenario it is reset to must have the same values."""
        ...

    def facts(self, b: int = 0) -> RobotFacts:
        """The robots of environment ``b`` (see :class:`RobotFacts`)."""
        ...

    def versions(self) -> tuple[int, int]:
        """Counters for caches of :meth:`facts`: the first moves when a status changes (a
        release, an arrival) or an episode starts, the second when slots swap."""
        ...

    def swapped(self) -> npt.NDArray[np.int64]:
        """The robots (indices ``b * N + i``) of the latest slot swap (the second of :meth:`versions`)."""
        ...

    def render_text(self, b: int = 0) -> str:
        """Environment ``b`` as text, one character a cell."""
        ...

    def episode_metrics(self, b: int) -> dict[str, Any]:
        """Metrics of environment ``b``'s episode so far (keys ``metric_names``)."""
        ...

    def extra_infos(self, robots: npt.NDArray[np.int64]) -> dict[str, list[Any]]:
        """Backend-specific info values of ``robots`` of environment 0: key -> one value per robot."""
        ...

    def render_rgb(self, b: int = 0) -> npt.NDArray[np.uint8]:
        """An RGB frame of environment ``b``."""
        ...


def backend_class(name: str) -> type[Backend]:
    """The class registered as backend ``name`` (imported now)."""
    check_choice("backend", name, BACKEND_NAMES)
    module, _, attr = BACKENDS[name].implementation.partition(":")
    cls: type[Backend] = getattr(importlib.import_module(module), attr)
    return cls


def batched_backend(name: Any, who: str, hint: str = "") -> str:
    """``name`` checked as a registered backend that batches environments, for ``who`` (a vector
    env); the error names the allowed ones (and ``hint``, what to do instead)."""
    backend = check_choice("backend", name, BACKEND_NAMES)
    if not backend_class(backend).batched:
        batched = [n for n in BACKEND_NAMES if backend_class(n).batched]
        raise ValueError(
            f"backend: {who} batches environments, which backend {backend!r} cannot "
            f"(allowed: {', '.join(map(repr, batched))}){hint}"
        )
    return backend


def make_backend(scenarios: list[Scenario], config: EnvConfig) -> Backend:
    """Backend ``config.backend`` over ``scenarios`` (one per environment), with ``config.options``."""
    cls = backend_class(config.backend)
    if len(scenarios) > 1 and not cls.batched:
        raise ValueError(f"backend {config.backend!r} runs one environment at a time, got {len(scenarios)} scenarios")
    return cls(scenarios, config)  # type: ignore[call-arg]


__all__ = ["BACKENDS", "BACKEND_NAMES", "Backend", "RobotFacts", "StepResult", "backend_class", "make_backend"]
