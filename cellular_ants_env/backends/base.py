"""What every backend built on the CA world shares: the world, the observer and the scoring
(a backend adds how a step moves the robots and what its sensors read)."""

from __future__ import annotations

from typing import Any

import numpy as np
import numpy.typing as npt

from cellular_ants_env.backends import RobotFacts
from cellular_ants_env.backends.scoring import Scoring
from cellular_ants_env.config import EnvConfig
from cellular_ants_env.core.geometry import shape_cells
from cellular_ants_env.core.observe import Observer
from cellular_ants_env.core.scenario import Scenario
from cellular_ants_env.core.world import World
from cellular_ants_env.layout import FIELD_SIZES, ObservationLayout, StateLayout
from cellular_ants_env.render.frames import render_text

OBSERVATION_SIZE = sum(size for _, size in FIELD_SIZES)


def estimate_bytes(scenarios: list[Scenario], geodesic: bool) -> int:
    """Bytes the simulation of ``scenarios`` holds, about. Per env: each padded cell's code,
    last deposit and move-claim scratch (13 bytes), with geodesic progress the world's distance
    to each robot's nest (4 bytes per robot and cell), the observations (one float32 per layout
    value and robot) and the moving obstacles' footprints (8 bytes per cell of a shape and
    position of its track, padded to the batch's largest: ``World.movers.frames``). Per distinct
    scenario (envs drawn as the same map share it): its obstacle mask (1 byte a cell) and, with
    geodesic progress, its own distance fields (4 bytes per robot and cell). Counted from the
    declarations, before anything is built; ``tests/env/test_memory.py`` holds it to what numpy
    allocates."""
    first = scenarios[0]
    cells = (first.height + 2) * (first.width + 2)
    per_robot_cell = 4 if geodesic else 0
    per_env = cells * (13 + first.n_robots * per_robot_cell) + first.n_robots * OBSERVATION_SIZE * 4
    per_scenario = first.height * first.width * (1 + first.n_robots * per_robot_cell)
    movers = [s.moving_obstacles for s in scenarios]
    n_max = max(len(m) for m in movers)
    if n_max:
        t_max = max(o.track_length() for m in movers for o in m)
        f_max = max(shape_cells(o.shape) for m in movers for o in m)
        per_env += n_max * t_max * f_max * 8
    return len(scenarios) * per_env + len({id(s) for s in scenarios}) * per_scenario


class CABackend:
    """The CA parts of a backend over ``scenarios`` (one per environment)."""

    def __init__(self, scenarios: list[Scenario], config: EnvConfig) -> None:
        self.config = config
        first = scenarios[0]
        self.layout = ObservationLayout(first.height, first.width, first.levels, first.group_size)
        self.state_layout = StateLayout(first.height, first.width, first.levels, first.group_size, first.n_robots)
        geodesic = config.progress == "geodesic" or (config.progress == "auto" and first.geodesic_affordable)
        need = estimate_bytes(scenarios, geodesic)
        if need > config.memory_budget * 2**30:
            hint = ", or progress='chebyshev'" if geodesic else ""
            raise ValueError(
                f"scenario {first.name!r} ({len(scenarios)} x {first.height} x {first.width} cells, {first.n_robots} "
                f"robots) needs about {need / 2**30:.1f} GiB, more than memory_budget={config.memory_budget:g} GiB; "
                f"allowed: raise memory_budget{hint}"
            )
        self.world = World(
            scenarios, geodesic=geodesic, slot_swaps=config.slot_swaps, corner_cutting=config.corner_cutting
        )
        self.observer = Observer(self.world, self.layout, config.radio_range)
        self._facts: tuple[Any, Any, Any, Any, RobotFacts] | None = None
        self.scoring = Scoring(self.world, config)

    @property
    def batch(self) -> int:
        return self.world.batch

    @property
    def n_robots(self) -> int:
        return self.world.n_robots

    @property
    def max_cycles(self) -> npt.NDArray[np.int64]:
        return self.scoring.max_cycles

    def done(self) -> npt.NDArray[np.bool_]:
        return self.scoring.done()

    def state(self, b: int = 0) -> npt.NDArray[np.int16]:
        return self.world.paper_state(b)

    def global_states(self) -> npt.NDArray[np.float32]:
        return self.world.global_states(self.state_layout)

    def shape(self) -> dict[str, int]:
        return self.world.shape()

    def facts(self, b: int = 0) -> RobotFacts:
        w = self.world
        cached = self._facts
        if b == 0 and cached is not None:  # views stay valid until a reset (or a numpy-path swap) replaces arrays
            ints, coords, status, neighbour, facts = cached
            if ints is w.ints and coords is w.coords and status is w.status and neighbour is w.neighbour:
                return facts
        cell, nest = w.position[b], w.nest[b]  # global flat cells: env b's own numbering past env 0
        if b:
            cell, nest = cell - w.grid_base[b], nest - w.grid_base[b]
        facts = RobotFacts(
            cell, nest, w.group[b], w.slot[b], w.status[b], w.arrival_step[b], w.robot_rc[b], w.nest_rc[b],
            w.neighbour[b],
        )  # fmt: skip
        if b == 0:
            self._facts = (w.ints, w.coords, w.status, w.neighbour, facts)
        return facts

    def versions(self) -> tuple[int, int]:
        return self.world.events, self.world.link_events

    def swapped(self) -> npt.NDArray[np.int64]:
        return self.world.swapped

    def render_text(self, b: int = 0) -> str:
        return render_text(self.world, b)

    def extra_infos(self, robots: npt.NDArray[np.int64]) -> dict[str, list[Any]]:
        return {}
