"""PettingZoo environments: the native ``ParallelEnv`` and its AEC form."""

from __future__ import annotations

from typing import Any

from cellular_ants_env.core.scenario import Scenario
from cellular_ants_env.env.aec import CellularAntsAECEnv
from cellular_ants_env.env.parallel import CellularAntsEnv


def parallel_env(
    scenario: str | Scenario | list[str | Scenario] = "paper_rect",
    backend: str = "grid",
    max_cycles: int | None = None,
    render_mode: str | None = None,
    **overrides: Any,
) -> CellularAntsEnv:
    """A ``ParallelEnv`` of ``scenario`` (a preset name, ``"<family>/<seed>"``, a family name
    that draws a training map at every reset, a ``Scenario``, or a list of those that share a
    size and team: each reset draws one entry, uniformly) on ``backend`` ``"grid"`` or
    ``"physics"``. ``overrides`` may set the scenario's ``levels``,
    ``evaporation_period``, ``release_interval`` and ``max_steps``, and the env's
    ``radio_range``, ``rewards`` (a ``RewardWeights`` or a dict of its fields), ``progress``,
    ``slot_swaps``, ``corner_cutting``, ``on_arrival``, ``info_metrics``, ``memory_budget``, and the
    backend's options: ``options=`` (its options dataclass, ``GridOptions`` or ``PhysicsOptions``,
    or a dict of its fields) or its fields as keywords (``kernels="numpy"`` on the grid,
    ``cell_mm=100`` on the physics backend; ``physics={...}`` is still accepted there)."""
    return CellularAntsEnv(scenario, backend=backend, max_cycles=max_cycles, render_mode=render_mode, **overrides)


def env(
    scenario: str | Scenario | list[str | Scenario] = "paper_rect",
    backend: str = "grid",
    max_cycles: int | None = None,
    render_mode: str | None = None,
    **overrides: Any,
) -> CellularAntsAECEnv:
    """The AEC form of :func:`parallel_env`: a native AEC env over the ParallelEnv, turn by turn
    the same as PettingZoo's ``OrderEnforcingWrapper(parallel_to_aec(...))`` of it."""
    return CellularAntsAECEnv(
        parallel_env(scenario, backend=backend, max_cycles=max_cycles, render_mode=render_mode, **overrides)
    )


__all__ = ["CellularAntsAECEnv", "CellularAntsEnv", "env", "parallel_env"]
