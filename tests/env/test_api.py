"""PettingZoo's own checkers, the registry, spaces and the info contract."""

from __future__ import annotations

import numpy as np
import pettingzoo
import pytest
from pettingzoo.test import api_test, max_cycles_test, parallel_api_test, parallel_seed_test, render_test

import cellular_ants_env as ca
from cellular_ants_env.backends.scoring import EPISODE_METRICS

SCENARIOS = ["paper_rect", "paper_dynamic", "moving/1000000"]


@pytest.mark.parametrize("scenario", SCENARIOS)
def test_parallel_api(scenario: str) -> None:
    parallel_api_test(ca.parallel_env(scenario), num_cycles=200)


@pytest.mark.parametrize("scenario", SCENARIOS)
def test_parallel_seed(scenario: str) -> None:
    parallel_seed_test(lambda: ca.parallel_env(scenario), num_cycles=100)


def test_parallel_seed_with_a_family_drawing_maps() -> None:
    parallel_seed_test(lambda: ca.parallel_env("rects"), num_cycles=50)


def test_aec_api() -> None:
    api_test(ca.env("paper_rect"), num_cycles=60)


def test_max_cycles() -> None:
    max_cycles_test(ca)


def test_render_modes(monkeypatch: pytest.MonkeyPatch) -> None:
    pytest.importorskip("pygame")
    monkeypatch.setenv("SDL_VIDEODRIVER", "dummy")  # a window without a display

    def make(render_mode: str | None = None) -> object:
        return ca.env("paper_rect", render_mode=render_mode)

    render_test(make)


def test_human_window_opens_and_closes_headless(monkeypatch: pytest.MonkeyPatch) -> None:
    pygame = pytest.importorskip("pygame")
    monkeypatch.setenv("SDL_VIDEODRIVER", "dummy")
    env = ca.parallel_env("paper_rect", render_mode="human")
    env.reset(seed=0)
    assert env.render() is None and pygame.display.get_init()
    surface = pygame.display.get_surface()
    assert surface.get_size() == (25 * 16, 21 * 16)
    env.close()
    assert not pygame.display.get_init()


def test_registry_builds_both_forms() -> None:
    assert "cellular_ants/paper_rect-v1" in ca.ENV_IDS
    par = pettingzoo.make("parallel", "cellular_ants/paper_ellipse-v1")
    assert isinstance(par, ca.CellularAntsEnv) and par.scenario.name == "paper_ellipse"
    aec = pettingzoo.make("aec", "cellular_ants/paper_dynamic-v1")
    aec.reset(seed=0)
    assert aec.agent_selection == "robot_0"
    assert ca.register_envs()  # idempotent


def test_spaces_are_built_once_and_observations_lie_in_them() -> None:
    env = ca.parallel_env("paper_dynamic")
    assert env.observation_space("robot_3") is env.observation_space("robot_3")
    assert env.action_space("robot_3").n == 9
    obs, _ = env.reset(seed=0)
    rng = np.random.default_rng(0)
    while env.agents:
        for agent, o in obs.items():
            assert o.dtype == np.float32 and env.observation_space(agent).contains(o), agent
        obs, *_ = env.step({a: int(rng.integers(0, 9)) for a in env.agents})
    assert env.state_space.contains(env.state())


def test_infos_carry_the_contract_and_the_episode_metrics_at_the_end() -> None:
    env = ca.parallel_env("paper_rect", max_cycles=5)
    _, infos = env.reset(seed=0)
    assert set(infos["robot_0"]) >= {"cell", "nest", "group", "slot", "arrived"}
    assert infos["robot_0"]["cell"] == (0, 2) and infos["robot_5"]["cell"] is None
    assert (infos["robot_7"]["group"], infos["robot_7"]["slot"]) == (1, 2)
    for _ in range(5):
        _, _, terms, truncs, infos = env.step(dict.fromkeys(env.agents, 0))
    assert all(truncs.values()) and not any(terms.values()) and env.agents == []
    for info in infos.values():
        assert set(info["episode"]) == set(EPISODE_METRICS)
    episode = infos["robot_0"]["episode"]
    assert episode["success_rate"] == 0.0 and episode["makespan"] == 5 and episode["collisions"] == 0


def test_greedy_on_an_empty_map_is_a_perfect_episode() -> None:
    from cellular_ants_env.policies import GreedyPolicy

    env = ca.parallel_env(ca.Scenario.from_ascii("S.S.S\n.....\n.....\n.....\nN.N.N", n_groups=1))
    obs, _ = env.reset(seed=0)
    policy = GreedyPolicy(env)
    while env.agents:
        obs, _, _, _, infos = env.step(policy.act({a: obs[a] for a in env.agents}))
    episode = next(iter(infos.values()))["episode"]
    assert episode == {
        "success_rate": 1.0,
        "success": True,
        "makespan": 4,
        "makespan_lower_bound": 4,
        "collisions": 0,
        "path_length": 12.0,
        "path_efficiency": 1.0,
        "formation_error": 0.0,
        "swaps": 0,
        "steps": 4,
    }


def test_family_scenario_draws_training_maps_from_the_reset_seed() -> None:
    env = ca.parallel_env("mixed")
    env.reset(seed=3)
    first = env.scenario.name
    env.reset(seed=3)
    assert env.scenario.name == first
    seeds = {int(env.reset(seed=s) and env.scenario.name.split("/")[1]) for s in range(5)}
    assert all(s in ca.FAMILIES["mixed"].train_seeds for s in seeds) and len(seeds) > 1


def test_reset_option_switches_scenario_of_the_same_size() -> None:
    env = ca.parallel_env("paper_rect")
    env.reset(seed=0, options={"scenario": "paper_ellipse"})
    assert env.scenario.name == "paper_ellipse"
    with pytest.raises(ValueError, match="make a new env"):
        env.reset(options={"scenario": ca.Scenario.from_ascii("S\nN", n_groups=1)})


def test_the_factory_works_without_a_registry(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.delattr(pettingzoo, "register")
    from cellular_ants_env.registration import register_envs

    assert register_envs() is False
    env = ca.parallel_env("paper_rect")
    env.reset(seed=0)
    assert env.agents == env.possible_agents
