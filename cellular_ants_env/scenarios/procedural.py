"""Procedural scenario families: random maps from a seed, always solvable.

Every family draws obstacles on the paper's grid and team (21 x 25, two subgroups of five,
starts in row 0, nests in rows 19-20) between rows 3 and 16, so starts and nests stay clear.
A map is accepted only when every robot's nest is reachable from its start on a path that
avoids the static obstacles and every cell any moving obstacle ever covers; otherwise the
generator draws again (from the same seeded stream, so a seed always gives the same map).

Seed ranges, the same for every family:

* training: ``0 <= seed < 1_000_000``;
* held-out: ``1_000_000 <= seed < 1_010_000`` (never used for training; evaluation uses the
  first seeds of this range).
"""

from __future__ import annotations

import zlib
from collections.abc import Callable
from dataclasses import dataclass
from typing import Literal

import numpy as np

from cellular_ants_env.core.distance import component_labels
from cellular_ants_env.core.geometry import Ellipse, MovingObstacle, Rect, Shape
from cellular_ants_env.core.scenario import Scenario
from cellular_ants_env.errors import check_int
from cellular_ants_env.scenarios.presets import PAPER_HEIGHT, PAPER_NESTS, PAPER_STARTS, PAPER_WIDTH

TRAIN_SEEDS = range(0, 1_000_000)
HELDOUT_SEEDS = range(1_000_000, 1_010_000)
ALL_SEEDS = range(TRAIN_SEEDS.start, HELDOUT_SEEDS.stop)
ROW_MIN, ROW_MAX = 3, 16  # obstacles live in these rows (inclusive)
MAX_ATTEMPTS = 1000

Drawer = Callable[[np.random.Generator], tuple[list[Shape], list[MovingObstacle]]]


def _rect(rng: np.random.Generator) -> Rect:
    height, width = int(rng.integers(1, 5)), int(rng.integers(2, 8))
    row = int(rng.integers(ROW_MIN, ROW_MAX - height + 2))
    col = int(rng.integers(0, PAPER_WIDTH - width + 1))
    return Rect(row, col, height, width)


def _ellipse(rng: np.random.Generator) -> Ellipse:
    ra, rb = float(rng.uniform(1.0, 3.0)), float(rng.uniform(1.5, 4.5))
    row = float(rng.uniform(ROW_MIN + ra, ROW_MAX - ra))
    col = float(rng.uniform(0.0, PAPER_WIDTH - 1.0))
    return Ellipse(round(row, 2), round(col, 2), round(ra, 2), round(rb, 2))


def _draw_rects(rng: np.random.Generator) -> tuple[list[Shape], list[MovingObstacle]]:
    return [_rect(rng) for _ in range(int(rng.integers(1, 5)))], []


def _draw_ellipses(rng: np.random.Generator) -> tuple[list[Shape], list[MovingObstacle]]:
    return [_ellipse(rng) for _ in range(int(rng.integers(1, 4)))], []


def _draw_mixed(rng: np.random.Generator) -> tuple[list[Shape], list[MovingObstacle]]:
    count = int(rng.integers(2, 6))
    return [_rect(rng) if rng.random() < 0.5 else _ellipse(rng) for _ in range(count)], []


def _draw_moving(rng: np.random.Generator) -> tuple[list[Shape], list[MovingObstacle]]:
    static: list[Shape] = [_rect(rng) for _ in range(int(rng.integers(0, 3)))]
    movers = []
    for _ in range(int(rng.integers(1, 3))):
        height, width = int(rng.integers(1, 3)), int(rng.integers(2, 4))
        row = int(rng.integers(ROW_MIN, ROW_MAX - height + 2))
        room_down = ROW_MAX - (row + height - 1)  # rows free below the shape
        if rng.random() < 0.7 or room_down < 2:  # sweep sideways
            col = int(rng.integers(0, PAPER_WIDTH - width - 2))
            span = int(rng.integers(3, min(9, PAPER_WIDTH - width - col) + 1))
            waypoint = (0, span)
        else:  # sweep along the direction of travel
            col = int(rng.integers(0, PAPER_WIDTH - width + 1))
            waypoint = (int(rng.integers(2, room_down + 1)), 0)
        mode: Literal["bounce", "loop"] = "bounce" if rng.random() < 0.7 else "loop"
        movers.append(
            MovingObstacle(
                Rect(row, col, height, width), waypoints=(waypoint,), period=int(rng.integers(1, 4)), mode=mode
            )
        )
    return static, movers


@dataclass(frozen=True)
class Family:
    """A procedural family: ``make(seed)`` builds map ``seed``; seed ranges are disjoint."""

    name: str
    description: str
    draw: Drawer
    train_seeds: range = TRAIN_SEEDS
    heldout_seeds: range = HELDOUT_SEEDS

    def make(self, seed: int) -> Scenario:
        """Scenario number ``seed`` of the family (deterministic, solvable)."""
        seed = check_int(f"{self.name} seed", seed, minimum=ALL_SEEDS.start, maximum=ALL_SEEDS.stop - 1)
        key = zlib.crc32(self.name.encode())  # stable across processes (unlike hash())
        rng = np.random.default_rng([key, seed])
        for _ in range(MAX_ATTEMPTS):
            shapes, movers = self.draw(rng)
            try:
                scenario = Scenario(
                    name=f"{self.name}/{seed}",
                    height=PAPER_HEIGHT,
                    width=PAPER_WIDTH,
                    starts=PAPER_STARTS,
                    nests=PAPER_NESTS,
                    obstacles=tuple(shapes),
                    moving_obstacles=tuple(movers),
                    description=self.description,
                )
            except ValueError:
                continue  # unreachable nest or a mover over a start/nest: draw again
            if _clear_of_movers(scenario):
                return scenario
        raise RuntimeError(f"family {self.name!r} found no solvable map for seed {seed} in {MAX_ATTEMPTS} draws")


def _clear_of_movers(scenario: Scenario) -> bool:
    """Every nest reachable from its start avoiding all cells the moving obstacles sweep."""
    if not scenario.moving_obstacles:
        return True
    blocked = scenario.static_mask.copy()
    for _, frames in scenario.moving_tracks:
        blocked |= frames.any(axis=0)
    labels = component_labels(~blocked)
    starts, nests = scenario.robot_starts, scenario.robot_nests
    start_labels = labels[starts[:, 0], starts[:, 1]]
    return bool(np.all((start_labels >= 0) & (start_labels == labels[nests[:, 0], nests[:, 1]])))


FAMILIES = {
    f.name: f
    for f in (
        Family("rects", "1-4 random rectangles on the paper's grid and team.", _draw_rects),
        Family("ellipses", "1-3 random ellipses on the paper's grid and team.", _draw_ellipses),
        Family("mixed", "2-5 random rectangles and ellipses on the paper's grid and team.", _draw_mixed),
        Family(
            "moving",
            "0-2 static rectangles and 1-2 moving rectangles (sweeping sideways or along the "
            "travel direction, one cell per 1-3 steps) on the paper's grid and team.",
            _draw_moving,
        ),
    )
}
