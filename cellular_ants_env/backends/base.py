"""What every backend built on the CA world shares: the world, the observer and the scoring
(a backend adds how a step moves the robots and what its sensors read)."""

from __future__ import annotations

from typing import Any

import numpy as np
import numpy.typing as npt

from cellular_ants_env.backends.scoring import Scoring
from cellular_ants_env.config import EnvConfig
from cellular_ants_env.core.observe import Observer
from cellular_ants_env.core.scenario import Scenario
from cellular_ants_env.core.world import World
from cellular_ants_env.layout import ObservationLayout


class CABackend:
    """The CA parts of a backend over ``scenarios`` (one per environment)."""

    def __init__(self, scenarios: list[Scenario], config: EnvConfig) -> None:
        self.config = config
        first = scenarios[0]
        self.layout = ObservationLayout(first.height, first.width, first.levels, first.group_size)
        geodesic = config.progress == "geodesic" or (config.progress == "auto" and first.geodesic_affordable)
        self.world = World(scenarios, geodesic=geodesic, slot_swaps=config.slot_swaps)
        self.observer = Observer(self.world, self.layout, config.radio_range)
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

    def extra_infos(self, robots: npt.NDArray[np.int64]) -> dict[str, list[Any]]:
        return {}
