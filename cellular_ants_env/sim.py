"""The simulation: the CA world, rewards and episode metrics over integer agent indices.

``Simulation`` steps ``B`` environments together (``B = 1`` for one env). It owns the
random generator. Agent names and dicts belong to :mod:`cellular_ants_env.env`, not here.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
import numpy.typing as npt

from cellular_ants_env.config import EnvConfig
from cellular_ants_env.core.observe import Observer
from cellular_ants_env.core.scenario import Scenario
from cellular_ants_env.core.world import MOVER, NEST, WALL, StepOutcome, World
from cellular_ants_env.layout import ObservationLayout
from cellular_ants_env.types import ACTIVE, ARRIVED, WAITING, paper_cell_codes

#: The public contract of ``infos[agent]["episode"]`` (leaderboards read these names).
EPISODE_METRICS: tuple[str, ...] = (
    "success_rate",
    "success",
    "makespan",
    "makespan_lower_bound",
    "collisions",
    "path_length",
    "path_efficiency",
    "formation_error",
    "swaps",
    "steps",
)


@dataclass
class StepResult:
    """Per-robot arrays ``(B, N)`` from one step (``truncated`` is ``(B,)``)."""

    observations: npt.NDArray[np.float32]  # (B, N, D)
    rewards: npt.NDArray[np.float64]
    terminated: npt.NDArray[np.bool_]
    truncated: npt.NDArray[np.bool_]
    done: npt.NDArray[np.bool_]  # (B,) all arrived or truncated
    collided: npt.NDArray[np.bool_]


class Simulation:
    """``B`` environments of one size, stepped together."""

    def __init__(self, scenarios: list[Scenario], config: EnvConfig) -> None:
        self.config = config
        first = scenarios[0]
        self.layout = ObservationLayout(first.height, first.width, first.levels, first.group_size)
        self.max_cycles = config.max_cycles if config.max_cycles is not None else first.max_steps
        geodesic = config.progress == "geodesic" or (config.progress == "auto" and first.geodesic_affordable)
        self.world = World(scenarios, geodesic=geodesic, slot_swaps=config.slot_swaps)
        self.observer = Observer(self.world, self.layout, config.radio_range)
        self._to_nest = self.layout.slices["to_nest"]
        self._start_metrics()

    @property
    def batch(self) -> int:
        return self.world.batch

    @property
    def n_robots(self) -> int:
        return self.world.n_robots

    def reset(self, scenarios: list[Scenario]) -> npt.NDArray[np.float32]:
        """Lay out ``scenarios`` and return the first observations ``(B, N, D)``."""
        self.world.reset(scenarios)
        self._start_metrics()
        return self.observer.observe(self.world)

    def reset_envs(self, envs: list[int], scenarios: list[Scenario]) -> npt.NDArray[np.float32]:
        """Start new episodes in batch entries ``envs`` only; returns all observations ``(B, N, D)``."""
        self.world.reset_envs(envs, scenarios)
        for array in (self.collisions, self.path_length):
            array[envs] = 0
        self.formation_sum[envs] = 0.0
        self.formation_steps[envs] = 0
        self._remaining[envs] = self._distance_to_nest(None)[envs]
        return self.observer.observe(self.world)

    def _start_metrics(self) -> None:
        b, n = self.world.batch, self.world.n_robots
        self.collisions = np.zeros((b, n), dtype=np.int64)
        self.path_length = np.zeros((b, n), dtype=np.float64)
        self.formation_sum = np.zeros(b, dtype=np.float64)
        self.formation_steps = np.zeros(b, dtype=np.int64)
        self._remaining = self._distance_to_nest(None)
        self._events = -1

    def _refresh(self) -> None:
        """Event-driven quantities: who is active, which formation pairs count."""
        world = self.world
        b, n = world.batch, world.n_robots
        status = world.status
        b_idx = np.arange(b)[:, None]
        robot = b_idx * n + np.arange(n)
        self._active = (status == ACTIVE).astype(np.float64)
        right, left = world.neighbour[..., 1], world.neighbour[..., 0]
        safe_right = np.maximum(right, 0)
        counted = (
            (right >= 0)
            & (status != WAITING)
            & (status[b_idx, safe_right] != WAITING)
            & ~((status == ARRIVED) & (status[b_idx, safe_right] == ARRIVED))
        )  # (B, N): the pair (i, right neighbour of i) counts
        self._pair_counted = counted.astype(np.float64)
        self._right_idx = np.where(right >= 0, b_idx * n + safe_right, robot)
        self._left_idx = np.where(left >= 0, b_idx * n + np.maximum(left, 0), robot)
        n_pairs = counted.sum(axis=1)
        self._has_pairs = n_pairs > 0
        self._inv_pairs = 1.0 / np.maximum(n_pairs, 1)
        left_counted = (left >= 0) & counted[b_idx, np.maximum(left, 0)]
        self._inv_terms = 1.0 / np.maximum(counted.astype(np.int64) + left_counted, 1)
        self._has_left = (left >= 0).astype(np.float64)
        self._no_env = np.zeros(b, dtype=bool)
        self._no_env.setflags(write=False)
        self._events = world.events
        self._link_events = world.link_events

    # ------------------------------------------------------------------ step
    def step(self, actions: npt.NDArray[np.int64]) -> StepResult:
        """Advance all environments by one step with validated ``(B, N)`` actions in 0..8."""
        world = self.world
        was_active = self._step_start()
        outcome = world.step(actions)
        self.collisions += outcome.collided
        self.path_length.reshape(-1)[outcome.moved] += outcome.moved_length
        return self._score(outcome, was_active, self.observer.observe(world))

    def _step_start(self) -> npt.NDArray[np.float64]:
        """Refresh the event-driven caches if needed; returns who is active before the step
        ``(B, N)`` (as floats)."""
        world = self.world
        if world.events != self._events or world.link_events != self._link_events:
            self._refresh()
        return self._active

    def _score(
        self, outcome: StepOutcome, was_active: npt.NDArray[np.float64], obs: npt.NDArray[np.float32]
    ) -> StepResult:
        """Rewards, terminations and formation metrics of a step whose ``outcome`` is known."""
        world = self.world

        chebyshev = np.abs(obs[..., self._to_nest]).max(axis=-1)  # (B, N) float32
        remaining = self._distance_to_nest(chebyshev)
        progress = self._remaining - remaining  # 0 for robots that did not move
        if len(outcome.swapped):
            progress.reshape(-1)[outcome.swapped] = 0.0  # a new nest is not progress
        self._remaining = remaining
        robot_dev = self._formation_deviation(chebyshev)

        w = self.config.rewards
        rewards = w.progress * progress - w.collision * outcome.collided
        rewards -= (w.step + w.formation * robot_dev) * was_active
        if outcome.arrived_now is not world.no_arrival:
            rewards += w.arrival * outcome.arrived_now
        if world.t_max >= self.max_cycles or outcome.arrived_now is not world.no_arrival:
            all_arrived = world.n_arrived == world.n_robots
            truncated = (world.t >= self.max_cycles) & ~all_arrived
            done = truncated | all_arrived
        else:
            truncated = done = self._no_env
        return StepResult(obs, rewards, outcome.arrived_now, truncated, done, outcome.collided)

    def _distance_to_nest(self, chebyshev: npt.NDArray[np.float32] | None) -> npt.NDArray[np.float32]:
        """Distance behind the progress reward (geodesic or Chebyshev, see ``EnvConfig``)."""
        if self.world.geodesic:
            return self.world.geodesic_to_nest()
        if chebyshev is None:
            points = self.world.points
            return np.abs(points[1] - points[0]).max(axis=-1).astype(np.float32)
        return chebyshev

    def _formation_deviation(self, remaining: npt.NDArray[np.float32]) -> npt.NDArray[np.float64]:
        """Line-formation deviation now; adds the per-env mean pair deviation to the
        episode's running sum and returns each robot's mean deviation ``(B, N)``.

        A pair of neighbouring slots deviates by the difference of their Chebyshev distances
        to their nests (0 when they are level, as in a straight-line formation advancing
        together). Pairs count while both robots are released and not both arrived (the pair
        set is taken at the start of the step).
        """
        flat = remaining.reshape(-1)
        dev = np.abs(remaining - flat[self._right_idx]) * self._pair_counted  # (B, N)
        self.formation_sum += dev.sum(axis=1) * self._inv_pairs
        self.formation_steps += self._has_pairs
        from_left = dev.reshape(-1)[self._left_idx] * self._has_left  # the pair (left of i, i)
        return (dev + from_left) * self._inv_terms

    # ------------------------------------------------------------------ metrics
    def done(self) -> npt.NDArray[np.bool_]:
        """``(B,)`` whether each episode is over (all arrived, or ``max_cycles`` reached)."""
        w = self.world
        return (w.n_arrived == w.n_robots) | (w.t >= self.max_cycles)

    def episode_metrics(self, b: int) -> dict[str, Any]:
        """Metrics of environment ``b``'s episode so far (see ``EPISODE_METRICS``)."""
        w = self.world
        scenario = w.scenarios[b]
        arrived = w.status[b] == ARRIVED
        success = bool(arrived.all())
        # path efficiency over the robots that arrived: straight line start -> nest over travelled
        delta = w.points[1, b, arrived] - scenario.robot_starts[arrived]
        straight = float(np.hypot(delta[:, 0], delta[:, 1]).sum())
        travelled = float(self.path_length[b, arrived].sum())
        steps = int(self.formation_steps[b])
        return {
            "success_rate": float(arrived.mean()),
            "success": success,
            "makespan": int(w.arrival_step[b].max()) if success else int(w.t[b]),
            "makespan_lower_bound": scenario.makespan_lower_bound,
            "collisions": int(self.collisions[b].sum()),
            "path_length": float(self.path_length[b].sum()),
            "path_efficiency": straight / travelled if travelled > 0 else 0.0,
            "formation_error": float(self.formation_sum[b] / steps) if steps else 0.0,
            "swaps": int(w.swap_count[b]),
            "steps": int(w.t[b]),
        }

    # ------------------------------------------------------------------ state
    def state(self, b: int = 0) -> npt.NDArray[np.int16]:
        """``(H, W)`` grid of environment ``b`` in the paper's cell codes (see
        :func:`~cellular_ants_env.types.paper_cell_codes`): robot over obstacle over
        pheromone over nest over free."""
        w = self.world
        codes = paper_cell_codes(w.n_robots, w.levels)
        pher = w.pheromone()[b]
        grid = np.where(w.cells(NEST)[b], codes["nest"], codes["free"])
        grid = np.where(pher > 0, codes["pheromone_first"] - 1 + pher, grid)
        grid = np.where(w.cells(WALL | MOVER)[b], codes["obstacle"], grid)
        occupant = w.occupants()[b]
        grid = np.where(occupant > 0, occupant, grid)  # robot i is code i + 1
        return grid.astype(np.int16)
