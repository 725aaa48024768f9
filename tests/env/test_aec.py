"""The native AEC form: PettingZoo's API test, and turn by turn the same as PettingZoo's own
conversion of the ParallelEnv (``OrderEnforcingWrapper(parallel_to_aec(...))``)."""

from __future__ import annotations

from typing import Any

import numpy as np
import pytest
from pettingzoo.test import api_test
from pettingzoo.utils import conversions, wrappers

import cellular_ants_env as ca
from cellular_ants_env.env.aec import CellularAntsAECEnv


def converted(*args: Any, **kwargs: Any) -> Any:
    return wrappers.OrderEnforcingWrapper(conversions.parallel_to_aec(ca.parallel_env(*args, **kwargs)))


def same(a: Any, b: Any) -> bool:
    if isinstance(a, dict):
        return isinstance(b, dict) and a.keys() == b.keys() and all(same(a[k], b[k]) for k in a)
    if isinstance(a, (list, tuple)):
        return isinstance(b, (list, tuple)) and len(a) == len(b) and all(same(x, y) for x, y in zip(a, b))
    if isinstance(a, np.ndarray) or isinstance(b, np.ndarray):
        return bool(np.array_equal(np.asarray(a), np.asarray(b)))
    return bool(a == b)


def play(env: Any, seed: int, choose: Any) -> list[tuple[Any, ...]]:
    """Every turn's agent and ``last()``, with actions drawn from the turn's own mask."""
    env.reset(seed=seed)
    rng = np.random.default_rng(seed)
    turns = []
    for agent in env.agent_iter():
        observation, reward, terminated, truncated, info = env.last()
        turns.append((agent, observation, reward, terminated, truncated, info, list(env.agents), dict(env.rewards)))
        env.step(None if terminated or truncated else choose(rng, info))
    return turns


def masked(rng: np.random.Generator, info: dict[str, Any]) -> int:
    return int(rng.choice(np.flatnonzero(info["action_mask"])))


def anything(rng: np.random.Generator, info: dict[str, Any]) -> int:
    return int(rng.integers(9))


@pytest.mark.parametrize(
    ("scenario", "options", "choose"),
    [
        ("paper_rect", {}, masked),
        ("paper_dynamic", {"on_arrival": "leave"}, masked),
        ("paper_ellipse", {"max_cycles": 30}, anything),  # truncated, refused moves
        ("traps/5", {"on_arrival": "leave", "observation_format": "dict"}, anything),
        ("open_12x12_r3", {"on_arrival": "leave", "max_cycles": 40}, masked),
        ("open_24x24_r12", {"on_arrival": "leave"}, masked),  # robot_10 sorts before robot_2
    ],
)
@pytest.mark.parametrize("seed", [0, 7])
def test_turn_by_turn_the_same_as_pettingzoos_conversion(
    scenario: str, options: dict[str, Any], choose: Any, seed: int
) -> None:
    ours = play(ca.env(scenario, **options), seed, choose)
    theirs = play(converted(scenario, **options), seed, choose)
    assert len(ours) == len(theirs) > 20
    for k, (mine, other) in enumerate(zip(ours, theirs)):
        assert same(list(mine), list(other)), f"turn {k}: {mine[0]} against {other[0]}"


@pytest.mark.parametrize("on_arrival", ["stay", "leave"])
def test_the_native_form_passes_pettingzoos_api_test(on_arrival: str) -> None:
    env = ca.env("paper_rect", on_arrival=on_arrival)
    assert isinstance(env, CellularAntsAECEnv)
    api_test(env, num_cycles=60)


def test_out_of_order_use_is_refused_by_name() -> None:
    env = ca.env("paper_rect")
    for call in (lambda: env.step(0), lambda: env.last(), lambda: env.observe("robot_0")):
        with pytest.raises(RuntimeError, match=r"called before reset\(\); call env.reset\(\) first"):
            call()
    env.reset(seed=0)
    while env.agents:
        _, _, terminated, truncated, _ = env.last()
        if terminated or truncated:
            with pytest.raises(ValueError, match="when an agent is dead, the only valid action is None"):
                env.step(0)
            break
        env.step(0)


def test_unwrapped_is_the_parallel_env_with_its_metrics() -> None:
    env = ca.env("paper_rect", max_cycles=5)
    env.reset(seed=0)
    for _ in env.agent_iter():
        _, _, terminated, truncated, _ = env.last()
        env.step(None if terminated or truncated else 0)
    assert isinstance(env.unwrapped, ca.CellularAntsEnv)
    assert env.episode_metrics() == env.unwrapped.episode_metrics()
    assert env.episode_metrics()["steps"] == 5
