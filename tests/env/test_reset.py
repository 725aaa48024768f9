"""Switching scenarios at reset: the new scenario's evaporation and episode length apply, and a
scenario of another size is refused before anything changes."""

from __future__ import annotations

import dataclasses

import pytest

import cellular_ants_env as ca


def short_paper_rect() -> ca.Scenario:
    return dataclasses.replace(ca.get_scenario("paper_rect"), name="short", evaporation_period=1, max_steps=30)


def pheromone_north_of_robot_0(env: ca.CellularAntsEnv, obs: dict) -> float:
    return float(env.layout.get(obs["robot_0"], "pheromone")[1])  # Moore index 1: the north cell


def run_out(env: ca.CellularAntsEnv, obs: dict) -> tuple[list[float], int]:
    """robot_0 steps south once, then everybody stays: the trail's level seen from robot_0 after
    each step, and the number of steps until the episode ends."""
    levels, steps = [], 0
    while env.agents:
        actions = dict.fromkeys(env.agents, 0)
        if steps == 0:
            actions["robot_0"] = 5  # S
        obs, _, _, truncations, _ = env.step(actions)
        steps += 1
        if steps <= 3:
            levels.append(pheromone_north_of_robot_0(env, obs))
    assert all(truncations.values())
    return levels, steps


def test_a_scenario_switched_at_reset_brings_its_evaporation_and_episode_length() -> None:
    env = ca.parallel_env("paper_rect")
    obs, _ = env.reset(seed=0, options={"scenario": short_paper_rect()})
    assert run_out(env, obs) == ([10.0, 9.0, 8.0], 30)  # one level a step, truncated at 30
    obs, _ = env.reset(seed=0, options={"scenario": "paper_rect"})  # and back
    assert run_out(env, obs) == ([10.0, 10.0, 10.0], 100)


def test_max_cycles_given_to_the_env_wins_over_every_scenario() -> None:
    env = ca.parallel_env("paper_rect", max_cycles=12)
    obs, _ = env.reset(seed=0, options={"scenario": short_paper_rect()})
    assert run_out(env, obs)[1] == 12


def test_a_scenario_of_another_size_is_refused_and_the_env_goes_on() -> None:
    env = ca.parallel_env("paper_rect")
    env.reset(seed=0)
    with pytest.raises(ValueError, match=r"scenario 'webots_rect' has height=70 but this env has height=21"):
        env.reset(seed=0, options={"scenario": "webots_rect"})
    assert env.scenario.name == "paper_rect"
    env.reset(seed=1)
    assert env.state().shape == (21, 25)
