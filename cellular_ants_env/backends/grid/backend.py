"""The grid backend: the paper's cellular automaton over the batched world (numpy only).

``GridBackend`` steps ``B`` environments of one size together (``B = 1`` for one env): the
world resolves the Moore moves, the observer builds the observations from the cell codes, and
:class:`~cellular_ants_env.backends.scoring.Scoring` scores the step. Agent names and dicts
belong to :mod:`cellular_ants_env.env`, not here.
"""

from __future__ import annotations

from typing import Any, ClassVar

import numpy as np
import numpy.typing as npt

from cellular_ants_env.backends import StepResult
from cellular_ants_env.backends.base import CABackend
from cellular_ants_env.backends.scoring import EPISODE_METRICS
from cellular_ants_env.core.scenario import Scenario
from cellular_ants_env.render.frames import render_rgb


class GridBackend(CABackend):
    """``B`` environments of one size on the CA grid (see the module docstring)."""

    name: ClassVar[str] = "grid"
    batched: ClassVar[bool] = True
    metric_names: tuple[str, ...] = EPISODE_METRICS
    info_keys: tuple[str, ...] = ()

    def reseed(self, rng: np.random.Generator) -> None:
        """The grid has no randomness of its own."""

    def reset(self, scenarios: list[Scenario]) -> npt.NDArray[np.float32]:
        """Lay out ``scenarios`` and return the first observations ``(B, N, D)``."""
        self.world.reset(scenarios)
        self.scoring.start()
        return self.observer.observe(self.world)

    def reset_envs(self, envs: list[int], scenarios: list[Scenario]) -> npt.NDArray[np.float32]:
        """Start new episodes in batch entries ``envs`` only; returns all observations ``(B, N, D)``."""
        self.world.reset_envs(envs, scenarios)
        self.scoring.start_envs(envs)
        return self.observer.observe(self.world)

    def step(self, actions: npt.NDArray[np.int64]) -> StepResult:
        """Advance all environments by one step with validated ``(B, N)`` actions in 0..8."""
        was_active = self.scoring.begin()
        outcome = self.world.step(actions)
        rewards, truncated, done = self.scoring.score(outcome, was_active)
        obs = self.observer.observe(self.world)
        return StepResult(obs, rewards, outcome.arrived_now, truncated, done, outcome.collided)

    def episode_metrics(self, b: int) -> dict[str, Any]:
        return self.scoring.episode_metrics(b)

    def render_rgb(self, b: int = 0) -> npt.NDArray[np.uint8]:
        return render_rgb(self.world, b)
