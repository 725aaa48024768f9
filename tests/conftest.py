"""Shared fixtures: ASCII maps and small helpers to drive an env with named moves."""

from __future__ import annotations

from typing import Any

import numpy as np
import pytest

import cellular_ants_env as ca
from cellular_ants_env.types import ACTION_NAMES

ACTION = {name: i for i, name in enumerate(ACTION_NAMES)}


def ascii_env(text: str, *, n_groups: int = 1, **kwargs: Any) -> ca.CellularAntsEnv:
    """A ParallelEnv on a map drawn in ASCII (``.`` free, ``#`` obstacle, ``S`` start, ``N`` nest)."""
    params = {
        k: kwargs.pop(k) for k in ("levels", "evaporation_period", "max_steps", "moving_obstacles") if k in kwargs
    }
    scenario = ca.Scenario.from_ascii(text, n_groups=n_groups, **params)
    return ca.parallel_env(scenario, **kwargs)


def act(env: ca.CellularAntsEnv, **moves: str) -> tuple[dict[str, Any], ...]:
    """Step with named moves (``robot_0="S"``); unnamed live robots stay."""
    actions = {a: ACTION[moves.get(a, "stay")] for a in env.agents}
    return env.step(actions)


def cell(env: ca.CellularAntsEnv, agent: str) -> tuple[int, int]:
    i = env.possible_agents.index(agent)
    r, c = env.world.robot_rc[0, i]
    return int(r), int(c)


@pytest.fixture
def rng() -> np.random.Generator:
    return np.random.default_rng(1234)
