"""PettingZoo's own checkers, the registry, spaces and the info contract."""

from __future__ import annotations

import numpy as np
import pettingzoo
import pytest
from pettingzoo.test import api_test, max_cycles_test, parallel_api_test, parallel_seed_test, render_test

import cellular_ants_env as ca
from cellular_ants_env.backends.scoring import EPISODE_METRICS
from cellular_ants_env.env.parallel import INFO_KEYS

SCENARIOS = ["paper_rect", "paper_dynamic", "moving/1000000"]
# a small map where random robots reach their nests within a few dozen steps
SMALL = ca.Scenario.from_ascii("S.S\n...\nN.N", n_groups=2, release_interval=2, max_steps=60)
MODES = ["stay", "leave"]


@pytest.mark.parametrize("on_arrival", MODES)
@pytest.mark.parametrize("scenario", [*SCENARIOS, SMALL])
def test_parallel_api(scenario: str | ca.Scenario, on_arrival: str) -> None:
    parallel_api_test(ca.parallel_env(scenario, on_arrival=on_arrival), num_cycles=200)


@pytest.mark.parametrize("on_arrival", MODES)
@pytest.mark.parametrize("scenario", [*SCENARIOS, SMALL])
def test_parallel_seed(scenario: str | ca.Scenario, on_arrival: str) -> None:
    parallel_seed_test(lambda: ca.parallel_env(scenario, on_arrival=on_arrival), num_cycles=100)


@pytest.mark.parametrize("on_arrival", MODES)
def test_random_robots_on_a_small_map_arrive_in_both_modes(on_arrival: str) -> None:
    env = ca.parallel_env(SMALL, on_arrival=on_arrival)
    rng = np.random.default_rng(3)
    arrivals = 0
    for seed in range(5):
        env.reset(seed=seed)
        while env.agents:
            _, _, terms, _, _ = env.step({a: int(rng.integers(0, 9)) for a in env.agents})
            everyone = len(terms) == 4
            assert everyone or on_arrival == "leave"
            assert all(terms.values()) or not any(terms.values()) or on_arrival == "leave"
        arrivals += sum(int(t) >= 0 for t in env.arrival_steps())
    assert arrivals > 0  # the episodes did see arrivals


def test_parallel_seed_with_a_family_drawing_maps() -> None:
    parallel_seed_test(lambda: ca.parallel_env("rects"), num_cycles=50)


@pytest.mark.parametrize("on_arrival", MODES)
@pytest.mark.parametrize("scenario", ["paper_rect", SMALL])
def test_aec_api(scenario: str | ca.Scenario, on_arrival: str) -> None:
    api_test(ca.env(scenario, on_arrival=on_arrival), num_cycles=60)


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
    assert "cellular_ants/paper_rect-v4" in ca.ENV_IDS
    par = pettingzoo.make("parallel", "cellular_ants/paper_ellipse-v4")
    assert isinstance(par, ca.CellularAntsEnv) and par.scenario.name == "paper_ellipse"
    aec = pettingzoo.make("aec", "cellular_ants/paper_dynamic-v4")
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


@pytest.mark.parametrize("on_arrival", ["stay", "leave"])
def test_infos_keep_their_keys_and_types_on_every_step(on_arrival: str) -> None:
    env = ca.parallel_env("paper_rect", max_cycles=30, on_arrival=on_arrival)
    obs, infos = env.reset(seed=0)
    keys = set(INFO_KEYS)
    assert infos["robot_0"]["cell"].tolist() == [0, 2] and infos["robot_5"]["cell"].tolist() == [-1, -1]
    assert infos["robot_5"]["waiting"] and not infos["robot_0"]["waiting"]
    assert (infos["robot_7"]["group"], infos["robot_7"]["slot"]) == (1, 2)
    rng = np.random.default_rng(0)
    while True:
        for agent, info in infos.items():
            assert set(info) == keys, agent
            assert all(isinstance(v, (int, float, bool, np.ndarray)) for v in info.values()), info
            assert info["cell"].shape == info["nest"].shape == (2,) and info["action_mask"].dtype == np.int8
            assert info["action_mask"].shape == (9,) and info["action_mask"][0] == 1
            assert np.array_equal(info["action_mask"], env.layout.action_masks(obs[agent][None])[0])
        if not env.agents:
            break
        obs, _, terms, truncs, infos = env.step({a: int(rng.integers(0, 9)) for a in env.agents})
    assert all(truncs.values()) and not any(terms.values())
    metrics = env.episode_metrics()
    assert set(metrics) == set(EPISODE_METRICS) and metrics["makespan"] == 30


def test_info_metrics_puts_the_metrics_in_the_last_infos() -> None:
    env = ca.parallel_env("paper_rect", max_cycles=3, info_metrics=True)
    env.reset(seed=0)
    for _ in range(3):
        _, _, _, _, infos = env.step(dict.fromkeys(env.agents, 0))
    assert all(info["cellular_ants"] == env.episode_metrics() for info in infos.values())
    assert infos["robot_0"]["cellular_ants"]["makespan"] == 3 and "episode" not in infos["robot_0"]


def test_greedy_on_an_empty_map_is_a_perfect_episode() -> None:
    from cellular_ants_env.policies import GreedyPolicy

    env = ca.parallel_env(ca.Scenario.from_ascii("S.S.S\n.....\n.....\n.....\nN.N.N", n_groups=1))
    obs, _ = env.reset(seed=0)
    policy = GreedyPolicy(env)
    while env.agents:
        obs, *_ = env.step(policy.act({a: obs[a] for a in env.agents}))
    episode = env.episode_metrics()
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
