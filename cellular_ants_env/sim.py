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
from cellular_ants_env.core.observe import observe
from cellular_ants_env.core.scenario import Scenario
from cellular_ants_env.core.world import World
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
    collided: npt.NDArray[np.bool_]


class Simulation:
    """``B`` environments of one size, stepped together."""

    def __init__(self, scenarios: list[Scenario], config: EnvConfig) -> None:
        self.config = config
        first = scenarios[0]
        self.layout = ObservationLayout(first.height, first.width, first.levels, first.group_size)
        self.max_cycles = config.max_cycles if config.max_cycles is not None else first.max_steps
        self.world = World(scenarios)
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
        return observe(self.world, self.layout, self.config.radio_range)

    def _start_metrics(self) -> None:
        b, n = self.world.batch, self.world.n_robots
        self.collisions = np.zeros((b, n), dtype=np.int64)
        self.path_length = np.zeros((b, n), dtype=np.float64)
        self.formation_sum = np.zeros(b, dtype=np.float64)
        self.formation_steps = np.zeros(b, dtype=np.int64)
        self.swaps = np.zeros(b, dtype=np.int64)
        self._remaining = self.world.geodesic_to_nest()

    # ------------------------------------------------------------------ step
    def step(self, actions: npt.NDArray[np.int64]) -> StepResult:
        """Advance all environments by one step with validated ``(B, N)`` actions in 0..8."""
        world = self.world
        was_active = world.status == ACTIVE
        outcome = world.step(actions)
        self.collisions += outcome.collided
        self.path_length += outcome.step_length

        remaining = world.geodesic_to_nest()
        progress = np.where(was_active, self._remaining - remaining, 0)
        self._remaining = remaining
        robot_dev = self._formation_deviation(self._chebyshev_to_nest())

        w = self.config.rewards
        rewards = (
            w.progress * progress
            - w.collision * outcome.collided
            - w.formation * robot_dev * was_active
            + w.arrival * outcome.arrived_now
            - w.step * was_active
        )
        truncated = (world.t >= self.max_cycles) & ~(world.status == ARRIVED).all(axis=1)
        obs = observe(world, self.layout, self.config.radio_range)
        return StepResult(obs, rewards, outcome.arrived_now, truncated, outcome.collided)

    def _chebyshev_to_nest(self) -> npt.NDArray[np.int64]:
        row, col = self.world.to_rc(self.world.position)
        nrow, ncol = self.world.to_rc(self.world.nest)
        return np.maximum(np.abs(nrow - row), np.abs(ncol - col))

    def _formation_deviation(self, remaining: npt.NDArray[np.int64]) -> npt.NDArray[np.float64]:
        """Line-formation deviation now; updates the episode's running formation error.

        A pair of neighbouring slots deviates by the difference of their Chebyshev distances
        to their nests (0 when they are level, as in a straight-line formation advancing
        together). Pairs count while both robots are released and not both arrived.
        The per-env mean pair deviation is added to the episode's running sum; returns each
        robot's mean deviation from its counted neighbours ``(B, N)``.
        """
        world = self.world
        b_idx = np.arange(world.batch)[:, None]
        right = world.neighbour[..., 1]
        safe = np.maximum(right, 0)
        status = world.status
        counted = (
            (right >= 0)
            & (status != WAITING)
            & (status[b_idx, safe] != WAITING)
            & ~((status == ARRIVED) & (status[b_idx, safe] == ARRIVED))
        )  # (B, N): pair (i, right of i)
        dev = np.where(counted, np.abs(remaining - remaining[b_idx, safe]), 0).astype(np.float64)
        n_pairs = counted.sum(axis=1)
        has_pairs = n_pairs > 0
        pair_mean = np.where(has_pairs, dev.sum(axis=1) / np.maximum(n_pairs, 1), 0.0)
        self.formation_sum += pair_mean
        self.formation_steps += has_pairs
        # each robot: its pair to the right plus the pair its left neighbour counts
        left = world.neighbour[..., 0]
        safe_left = np.maximum(left, 0)
        left_counted = (left >= 0) & counted[b_idx, safe_left]
        left_dev = np.where(left_counted, dev[b_idx, safe_left], 0.0)
        n_terms = counted.astype(np.int64) + left_counted
        robot_dev = (dev + left_dev) / np.maximum(n_terms, 1)
        return robot_dev

    # ------------------------------------------------------------------ metrics
    def done(self) -> npt.NDArray[np.bool_]:
        """``(B,)`` whether each episode is over (all arrived, or ``max_cycles`` reached)."""
        w = self.world
        return (w.status == ARRIVED).all(axis=1) | (w.t >= self.max_cycles)

    def episode_metrics(self, b: int) -> dict[str, Any]:
        """Metrics of environment ``b``'s episode so far (see ``EPISODE_METRICS``)."""
        w = self.world
        scenario = w.scenarios[b]
        arrived = w.status[b] == ARRIVED
        success = bool(arrived.all())
        # path efficiency over the robots that arrived: straight line start -> nest over travelled
        nest_row, nest_col = w.to_rc(w.nest[b, arrived])
        start = scenario.robot_starts[arrived]
        straight = float(np.hypot(nest_row - start[:, 0], nest_col - start[:, 1]).sum())
        travelled = float(self.path_length[b, arrived].sum())
        return {
            "success_rate": float(arrived.mean()),
            "success": success,
            "makespan": int(w.arrival_step[b].max()) if success else int(w.t[b]),
            "makespan_lower_bound": scenario.makespan_lower_bound,
            "collisions": int(self.collisions[b].sum()),
            "path_length": float(self.path_length[b].sum()),
            "path_efficiency": straight / travelled if travelled > 0 else 0.0,
            "formation_error": float(self.formation_sum[b] / self.formation_steps[b])
            if self.formation_steps[b]
            else 0.0,
            "swaps": int(self.swaps[b]),
            "steps": int(w.t[b]),
        }

    # ------------------------------------------------------------------ state
    def state(self, b: int = 0) -> npt.NDArray[np.int16]:
        """``(H, W)`` grid of environment ``b`` in the paper's cell codes (see
        :func:`~cellular_ants_env.types.paper_cell_codes`): robot over obstacle over
        pheromone over nest over free."""
        w = self.world
        codes = paper_cell_codes(w.n_robots, w.levels)
        inner = (b, slice(1, -1), slice(1, -1))
        pher = w.pheromone()[b]
        grid = np.where(w.nest_cell[inner], codes["nest"], codes["free"]).astype(np.int16)
        grid = np.where(pher > 0, codes["pheromone_first"] - 1 + pher, grid)
        grid = np.where(w.wall[inner] | w.mover[inner], codes["obstacle"], grid)
        occupant = w.occupant[inner].astype(np.int16)
        grid = np.where(occupant > 0, occupant, grid)  # robot i is code i + 1
        return grid.astype(np.int16)
