"""What a planner reads of an env once per episode: the padded static map, a distance field
per nest cell, the agents' indices and the moves as cell offsets; and, each step, the cells
of the moving obstacles."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
import numpy.typing as npt

from cellular_ants_env.types import MOVES

#: Bit of the world's cell codes for a moving obstacle (``core.world.MOVER``).
MOVER_BIT = 2
#: Distance of a cell from which a nest cannot be reached (large, and safe to add to).
FAR = np.iinfo(np.int32).max // 4


@dataclass(frozen=True)
class Board:
    """The static part of an episode's map, as planners use it (padded flat cells)."""

    padded_width: int
    static_open: npt.NDArray[np.bool_]  # (Hp * Wp,) no wall, no frame
    corner_cutting: bool
    distances: dict[int, npt.NDArray[np.int32]]  # nest cell -> steps to it from every cell
    index: dict[str, int]  # agent name -> robot index
    offsets: dict[int, int]  # cell offset of a move -> its action
    release_steps: npt.NDArray[np.int64]
    has_movers: bool

    @classmethod
    def of(cls, env: Any) -> Board:
        scenario = env.scenario
        h, w = scenario.height, scenario.width
        pw = w + 2
        static = np.ones((h + 2, w + 2), dtype=bool)
        static[1:-1, 1:-1] = scenario.static_mask
        corner_cutting = bool(env.config.corner_cutting)
        # the scenario's fields of every robot's initial nest (a slot swap exchanges nests, so
        # these are all the nests there are); cached on the scenario, which the env shares
        fields = scenario.nest_distances if corner_cutting else scenario.nest_distances_without_corners
        distances = {}
        for (r, c), field in zip(scenario.robot_nests.tolist(), fields):
            padded = np.full((h + 2, w + 2), FAR, dtype=np.int32)
            padded[1:-1, 1:-1] = np.minimum(field, FAR)
            distances[(r + 1) * pw + c + 1] = padded.reshape(-1)
        return cls(
            padded_width=pw,
            static_open=~static.reshape(-1),
            corner_cutting=corner_cutting,
            distances=distances,
            index={agent: i for i, agent in enumerate(env.possible_agents)},
            offsets={int(dr) * pw + int(dc): a for a, (dr, dc) in enumerate(MOVES.tolist())},
            release_steps=scenario.release_steps,
            has_movers=bool(scenario.moving_obstacles),
        )

    def mover_cells(self, env: Any) -> npt.NDArray[np.int64]:
        """The cells moving obstacles cover now (environment 0 of the env's world)."""
        world = getattr(env, "world", None)
        if world is None or not self.has_movers:
            return np.zeros(0, dtype=np.int64)
        return np.flatnonzero(world.code[: world.cells_per_grid] & MOVER_BIT).astype(np.int64)

    def open_now(self, movers: npt.NDArray[np.int64]) -> npt.NDArray[np.bool_]:
        """The cells a robot may stand on with the moving obstacles at ``movers``."""
        if not len(movers):
            return self.static_open
        out = self.static_open.copy()
        out[movers] = False
        return out
