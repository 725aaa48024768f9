"""Cellular robotic ants: a PettingZoo environment of robot teams crossing an unknown area
in formation, after Ioannidis, Sirakoulis and Andreadis (2015).

Quick start::

    import cellular_ants_env
    env = cellular_ants_env.parallel_env("paper_rect")
    observations, infos = env.reset(seed=0)
"""

from __future__ import annotations

from cellular_ants_env.backends.scoring import EPISODE_METRICS
from cellular_ants_env.config import EnvConfig, GridOptions, PhysicsConfig, PhysicsOptions, RewardWeights
from cellular_ants_env.core.geometry import Ellipse, MovingObstacle, Rect
from cellular_ants_env.core.scenario import Scenario
from cellular_ants_env.env import CellularAntsEnv, env, parallel_env
from cellular_ants_env.layout import ObservationLayout
from cellular_ants_env.registration import ENV_IDS, register_envs
from cellular_ants_env.scenarios import FAMILIES, PRESETS, get_scenario, scenario_names
from cellular_ants_env.types import ACTION_NAMES, MOVES

__version__ = "0.14.0"

__all__ = [
    "ACTION_NAMES",
    "ENV_IDS",
    "EPISODE_METRICS",
    "FAMILIES",
    "MOVES",
    "PRESETS",
    "CellularAntsEnv",
    "Ellipse",
    "EnvConfig",
    "GridOptions",
    "MovingObstacle",
    "ObservationLayout",
    "PhysicsConfig",
    "PhysicsOptions",
    "Rect",
    "RewardWeights",
    "Scenario",
    "env",
    "get_scenario",
    "parallel_env",
    "register_envs",
    "scenario_names",
]

register_envs()
