"""Rewards, terminations and the episode metrics of ``B`` environments, from the world's state.

Every backend composes one ``Scoring``: it calls :meth:`Scoring.begin` before it changes the
world in a step and :meth:`Scoring.score` after, with the step's
:class:`~cellular_ants_env.core.world.StepOutcome`. The episode's running sums (collisions,
path lengths, formation deviations) live here and nowhere else.
"""

from __future__ import annotations

from typing import Any, Final

import numpy as np
import numpy.typing as npt

from cellular_ants_env.config import EnvConfig
from cellular_ants_env.core.formation import counted_pairs, remaining_distance
from cellular_ants_env.core.world import StepOutcome, World
from cellular_ants_env.types import ACTIVE, ARRIVED

#: Keys of every backend's episode metrics (leaderboards read these names).
EPISODE_METRICS: Final[tuple[str, ...]] = (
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

FloatArr = npt.NDArray[np.float64]


class Scoring:
    """Rewards and episode metrics of a world's ``B`` environments (see the module docstring)."""

    def __init__(self, world: World, config: EnvConfig) -> None:
        self.world = world
        self.config = config
        self.start()

    def start(self) -> None:
        """Start every environment's episode (after the world's reset)."""
        b, n = self.world.batch, self.world.n_robots
        self.max_cycles = np.array([self._deadline(s.max_steps) for s in self.world.scenarios], dtype=np.int64)
        self.first_deadline = int(self.max_cycles.min())
        self.collisions = np.zeros((b, n), dtype=np.int64)
        self.path_length = np.zeros((b, n), dtype=np.float64)  # cells travelled by each robot
        self.formation_sum = np.zeros(b, dtype=np.float64)
        self.formation_steps = np.zeros(b, dtype=np.int64)
        self.remaining = self._distance_to_nest()
        self._events = -1

    def start_envs(self, envs: list[int]) -> None:
        """Start new episodes in environments ``envs`` (after the world's ``reset_envs``)."""
        for b in envs:
            self.max_cycles[b] = self._deadline(self.world.scenarios[b].max_steps)
        self.first_deadline = int(self.max_cycles.min())
        self.collisions[envs] = 0
        self.path_length[envs] = 0.0
        self.formation_sum[envs] = 0.0
        self.formation_steps[envs] = 0
        self.remaining[envs] = self._distance_to_nest()[envs]

    def _deadline(self, max_steps: int) -> int:
        return self.config.max_cycles if self.config.max_cycles is not None else max_steps

    def _refresh(self) -> None:
        """Event-driven quantities: who is active, which formation pairs count."""
        world = self.world
        b, n = world.batch, world.n_robots
        status = world.status
        b_idx = np.arange(b)[:, None]
        robot = b_idx * n + np.arange(n)
        self._active = (status == ACTIVE).astype(np.float64)
        right, left = world.neighbour[..., 1], world.neighbour[..., 0]
        counted = counted_pairs(status, world.neighbour)  # (B, N): the pair (i, right neighbour of i) counts
        self._pair_counted = counted.astype(np.float64)
        self._right_idx = np.where(right >= 0, b_idx * n + np.maximum(right, 0), robot)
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
    def begin(self) -> FloatArr:
        """Before a step changes the world: refresh the event-driven caches if needed; returns
        who is active ``(B, N)`` (as floats)."""
        world = self.world
        if world.events != self._events or world.link_events != self._link_events:
            self._refresh()
        return self._active

    def score(
        self, outcome: StepOutcome, was_active: FloatArr
    ) -> tuple[FloatArr, npt.NDArray[np.bool_], npt.NDArray[np.bool_]]:
        """Rewards ``(B, N)``, truncations ``(B,)`` and episode ends ``(B,)`` of a step whose
        ``outcome`` is known; adds the step to the episode's metrics."""
        world = self.world
        self.collisions += outcome.collided
        self.path_length.reshape(-1)[outcome.moved] += outcome.moved_length

        chebyshev = remaining_distance(world.robot_rc, world.nest_rc)  # (B, N)
        remaining = self._distance_to_nest(chebyshev)
        progress = self.remaining - remaining  # 0 for robots that did not move
        if len(outcome.swapped):
            progress.reshape(-1)[outcome.swapped] = 0.0  # a new nest is not progress
        self.remaining = remaining
        robot_dev = self._formation_deviation(chebyshev)

        w = self.config.rewards
        rewards = w.progress * progress - w.collision * outcome.collided
        rewards -= (w.step + w.formation * robot_dev) * was_active
        if outcome.arrived_now is not world.no_arrival:
            rewards += w.arrival * outcome.arrived_now
        if world.t_max >= self.first_deadline or outcome.arrived_now is not world.no_arrival:
            all_arrived = world.n_arrived == world.n_robots
            truncated = (world.t >= self.max_cycles) & ~all_arrived
            done = truncated | all_arrived
        else:
            truncated = done = self._no_env
        return rewards, truncated, done

    def _distance_to_nest(self, chebyshev: npt.NDArray[np.float32] | None = None) -> npt.NDArray[np.float32]:
        """Distance behind the progress reward (geodesic or Chebyshev, see ``EnvConfig``)."""
        if self.world.geodesic:
            return self.world.geodesic_to_nest()
        if chebyshev is None:
            return remaining_distance(self.world.robot_rc, self.world.nest_rc)
        return chebyshev

    def _formation_deviation(self, remaining: npt.NDArray[np.float32]) -> FloatArr:
        """Adds the per-env mean deviation of the counted formation pairs (see
        :mod:`cellular_ants_env.core.formation`; the pair set is taken at the start of the
        step) to the episode's running sum and returns each robot's mean deviation over the
        pairs it belongs to ``(B, N)``."""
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
        count, n = int(np.count_nonzero(arrived)), w.n_robots
        success = count == n
        # path efficiency over the robots that arrived: straight line start -> nest over travelled
        if success:  # no gathers: every robot counts
            delta = w.nest_rc[b] - scenario.robot_starts
            travelled = float(self.path_length[b].sum())
        else:
            delta = w.nest_rc[b, arrived] - scenario.robot_starts[arrived]
            travelled = float(self.path_length[b, arrived].sum())
        straight = float(np.hypot(delta[:, 0], delta[:, 1]).sum())
        steps = int(self.formation_steps[b])
        return {
            "success_rate": count / n,  # the mean of the arrived flags, exactly
            "success": success,
            "makespan": int(w.arrival_step[b].max()) if success else int(w.t[b]),
            "makespan_lower_bound": scenario.makespan_lower_bound,
            "collisions": int(self.collisions[b].sum()),
            "path_length": float(self.path_length[b].sum()),
            # at most 1: a body arrives once its centre is in the nest cell, short of the centre
            "path_efficiency": min(1.0, straight / travelled) if travelled > 0 else 0.0,
            "formation_error": float(self.formation_sum[b] / steps) if steps else 0.0,
            "swaps": int(w.swap_count[b]),
            "steps": int(w.t[b]),
        }
