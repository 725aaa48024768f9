"""The grid backend: the paper's cellular automaton over the batched world.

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
from cellular_ants_env.backends.grid import kernel
from cellular_ants_env.backends.scoring import EPISODE_METRICS
from cellular_ants_env.config import EnvConfig, GridOptions
from cellular_ants_env.core import jit
from cellular_ants_env.core.scenario import Scenario
from cellular_ants_env.render.frames import render_rgb

_NO_DISTANCES = np.zeros(1, dtype=np.float32)


class GridBackend(CABackend):
    """``B`` environments of one size on the CA grid (see the module docstring)."""

    name: ClassVar[str] = "grid"
    batched: ClassVar[bool] = True
    metric_names: tuple[str, ...] = EPISODE_METRICS
    info_keys: tuple[str, ...] = ()

    def __init__(self, scenarios: list[Scenario], config: EnvConfig) -> None:
        super().__init__(scenarios, config)
        kernels = config.options_of(GridOptions).kernels
        #: whether steps run the compiled kernel (``GridOptions.kernels``; the numpy path otherwise)
        self.compiled = kernels == "numba" or (kernels == "auto" and jit.AVAILABLE)
        if self.compiled:  # the first step compiles the kernel: say so once, before it
            jit.announce_compile(kernel.grid_step, "the grid kernel")
        self._params = params = np.zeros(kernel.N_PARAMS, dtype=np.int64)
        world = self.world  # what does not change from one reset to the next
        params[kernel.P_CELLS] = world.cells_per_grid
        params[kernel.P_PADDED_WIDTH] = world.padded_width
        params[kernel.P_GROUP_SIZE] = world.group_size
        params[kernel.P_SLOT_SWAPS] = world.slot_swaps
        params[kernel.P_CORNER_CUTTING] = world.corner_cutting
        params[kernel.P_GEODESIC] = world.geodesic
        params[kernel.P_RADIO] = -1 if config.radio_range is None else config.radio_range
        self._obs_size = self.layout.size
        self._state_key = (-1, -1)
        self._state: tuple[Any, ...] = ()
        self._counters = np.zeros(kernel.N_COUNTERS + world.batch * world.n_robots, dtype=np.int64)
        self._lut_source: npt.NDArray[np.int64] | None = None
        self._lut = np.zeros(1, dtype=np.float32)
        w = config.rewards
        self._weights = np.array([w.progress, w.collision, w.formation, w.arrival, w.step], dtype=np.float64)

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
        if self.compiled:
            return self._step_compiled(actions)
        was_active = self.scoring.begin()
        outcome = self.world.step(actions)
        rewards, truncated, done = self.scoring.score(outcome, was_active)
        obs = self.observer.observe(self.world)
        any_arrival = outcome.arrived_now is not self.world.no_arrival
        return StepResult(obs, rewards, outcome.arrived_now, truncated, done, outcome.collided, None, any_arrival)

    def _kernel_state(self) -> tuple[Any, ...]:
        """The state arrays :func:`~cellular_ants_env.backends.grid.kernel.grid_step` updates, in its
        order, and its parameters. Arrays are replaced only by resets and events, so the tuple is
        rebuilt when the world's event counters move."""
        world, scoring, params = self.world, self.scoring, self._params
        if world.pheromone_lut is not self._lut_source:  # a reset may change the period
            self._lut_source = world.pheromone_lut
            self._lut = world.pheromone_lut.astype(np.float32)
        params[kernel.P_T_MAX] = world.t_max  # the kernel keeps these two up to date itself
        params[kernel.P_NEXT_RELEASE] = world.next_release
        params[kernel.P_FIRST_DEADLINE] = scoring.first_deadline
        self._state_key = (world.events, world.link_events)
        return (
            world.code,
            world.deposit,
            world.claims,
            world.ints,
            world.status,
            world.coords,
            world.neighbour,
            world.per_env,
            world.axis,
            world.movers.frames,
            world.movers.block,
            world.nest_distance if world.geodesic else _NO_DISTANCES,
            self._lut,
            scoring.collisions,
            scoring.path_length,
            scoring.formation_sum,
            scoring.formation_steps,
            scoring.remaining,
            scoring.max_cycles,
            params,
            self._weights,
        )

    def _step_compiled(self, actions: npt.NDArray[np.int64]) -> StepResult:
        """:meth:`step` as one call of :func:`cellular_ants_env.backends.grid.kernel.grid_step`."""
        world = self.world
        if (world.events, world.link_events) != self._state_key:
            self._state = self._kernel_state()
        b, n = world.batch, world.n_robots
        obs = np.empty((b, n, self._obs_size), dtype=np.float32)  # fresh outputs: callers may keep them
        rewards = np.empty((b, n), dtype=np.float64)
        collided = np.empty((b, n), dtype=bool)
        arrived_now = np.empty((b, n), dtype=bool)
        masks = np.empty((b, n), dtype=np.int64)
        ends = np.empty((2, b), dtype=bool)
        counters = self._counters
        if actions.dtype != np.int64 or not actions.flags.c_contiguous:
            actions = np.ascontiguousarray(actions, dtype=np.int64)
        kernel.grid_step(actions, *self._state, obs, rewards, collided, arrived_now, masks, ends, counters)
        arrival_events, released, swaps, t_max, next_release, any_arrival = counters[: kernel.N_COUNTERS].tolist()
        swapped = counters[kernel.N_COUNTERS : kernel.N_COUNTERS + 2 * swaps].copy() if swaps else None
        world.after_compiled_step(t_max, next_release, arrival_events + released, swapped)
        if not any_arrival:
            arrived_now = world.no_arrival
        return StepResult(obs, rewards, arrived_now, ends[0], ends[1], collided, masks, bool(any_arrival))

    def episode_metrics(self, b: int) -> dict[str, Any]:
        return self.scoring.episode_metrics(b)

    def render_rgb(self, b: int = 0) -> npt.NDArray[np.uint8]:
        return render_rgb(self.world, b)
