"""Every kind of bad input raises ValueError/RuntimeError naming the field and what is allowed."""

from __future__ import annotations

from typing import Any

import numpy as np
import pytest

import cellular_ants_env as ca


@pytest.fixture
def env() -> ca.CellularAntsEnv:
    e = ca.parallel_env("paper_rect")
    e.reset(seed=0)
    return e


def all_stay(env: ca.CellularAntsEnv) -> dict[str, Any]:
    return dict.fromkeys(env.agents, 0)


@pytest.mark.parametrize(
    ("value", "message"),
    [
        (9, r"actions\['robot_3'\] must be an integer in 0..8"),
        (-1, r"actions\['robot_3'\] must be an integer in 0..8"),
        (float("nan"), r"actions\['robot_3'\].*got nan"),
        (2.0, r"actions\['robot_3'\].*got 2.0"),
        ("N", r"actions\['robot_3'\].*got 'N'"),
        (None, r"actions\['robot_3'\].*got None"),
        (np.array([1, 2]), r"actions\['robot_3'\]"),
        (True, r"actions\['robot_3'\].*got True"),
        (np.bool_(True), r"actions\['robot_3'\].*\(bool"),
        (np.float32(1.0), r"actions\['robot_3'\].*float32"),
        (2**63, r"actions\['robot_3'\] must be an integer in 0..8 .*got 9223372036854775808"),
        (np.uint64(9), r"actions\['robot_3'\].*got np.uint64\(9\)"),
        (np.array(1.0), r"actions\['robot_3'\]"),
    ],
)
def test_bad_action_values(env: ca.CellularAntsEnv, value: Any, message: str) -> None:
    actions = all_stay(env)
    actions["robot_3"] = value
    with pytest.raises(ValueError, match=message):
        env.step(actions)


def test_any_integer_type_is_an_action(env: ca.CellularAntsEnv) -> None:
    actions: dict[str, Any] = {a: np.int64(5) for a in env.agents}
    actions["robot_0"] = np.array(3)  # a 0-d array
    actions["robot_1"] = np.uint64(3)  # unsigned, mixed with signed
    actions["robot_2"] = np.int8(4)
    actions["robot_3"] = 5
    _, _, _, _, infos = env.step(actions)
    assert infos["robot_0"]["cell"].tolist() == [0, 3] and infos["robot_1"]["cell"].tolist() == [0, 8]


def test_unknown_missing_and_finished_agents(env: ca.CellularAntsEnv) -> None:
    actions = all_stay(env)
    actions["robot_99"] = 0
    with pytest.raises(ValueError, match="unknown agent 'robot_99'; agents are robot_0..robot_9"):
        env.step(actions)
    actions = all_stay(env)
    del actions["robot_4"]
    with pytest.raises(ValueError, match="missing action for agent.*robot_4"):
        env.step(actions)
    with pytest.raises(ValueError, match="must be a dict"):
        env.step([0] * 10)  # type: ignore[arg-type]


@pytest.mark.parametrize("on_arrival", ["stay", "leave"])
def test_an_action_for_an_arrived_robot_is_checked_and_ignored(on_arrival: str) -> None:
    env = ca.parallel_env(ca.Scenario.from_ascii("S.\nNS\n.N", n_groups=1), on_arrival=on_arrival)
    env.reset(seed=0)
    env.step({"robot_0": 5, "robot_1": 0})  # robot_0 onto its nest
    assert env.agents == (["robot_0", "robot_1"] if on_arrival == "stay" else ["robot_1"])
    _, rewards, _, _, infos = env.step({"robot_0": 3, "robot_1": 0})  # ignored: robot_0 stays home
    assert infos["robot_1"]["cell"].tolist() == [1, 1] and env.world.robot_rc[0, 0].tolist() == [1, 0]
    if on_arrival == "stay":
        assert rewards["robot_0"] == 0.0 and infos["robot_0"]["action_mask"].tolist() == [1] + [0] * 8
    with pytest.raises(ValueError, match=r"actions\['robot_0'\] must be an integer in 0..8"):
        env.step({"robot_0": 11, "robot_1": 0})  # still checked


def test_step_before_reset_and_after_the_end() -> None:
    env = ca.parallel_env("paper_rect", max_cycles=1)
    with pytest.raises(RuntimeError, match="before reset"):
        env.step({})
    with pytest.raises(RuntimeError, match="before reset"):
        env.state()
    env.reset(seed=0)
    env.step(all_stay(env))
    with pytest.raises(RuntimeError, match="after the episode ended"):
        env.step({})


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"backend": "webots"}, "backend must be one of 'grid'"),
        ({"render_mode": "window"}, "render_mode must be one of 'rgb_array', 'ansi', 'human'"),
        ({"max_cycles": 0}, "max_cycles must be >= 1, got 0"),
        ({"max_cycles": 2.5}, "max_cycles must be an integer"),
        ({"radio_range": -2}, "radio_range must be >= 1"),
        ({"levels": 0}, "Scenario.levels must be >= 1, got 0"),
        ({"evaporation_period": -3}, "Scenario.evaporation_period must be >= 1"),
        ({"release_interval": 200}, "release_interval=200"),
        ({"rewards": {"collision": -1.0}}, "rewards.collision must be >= 0.0"),
        ({"rewards": {"bonus": 1.0}}, "rewards: unknown field\\(s\\) bonus; allowed: progress"),
        ({"rewards": {"progress": float("nan")}}, "rewards.progress must be a finite number"),
        ({"speed": 3}, "unknown option.*speed.*allowed: levels"),
        ({"progress": "manhattan"}, "progress must be one of 'auto', 'geodesic', 'chebyshev'"),
        ({"on_arrival": "vanish"}, "on_arrival must be one of 'stay', 'leave'; got 'vanish'"),
        ({"info_metrics": 1}, "info_metrics must be one of True, False; got 1"),
        ({"scenario": "paper_circle"}, "unknown scenario 'paper_circle'; allowed: paper_rect"),
        ({"scenario": 7}, "scenario must be a preset name"),
    ],
)
def test_bad_configuration(kwargs: dict[str, Any], message: str) -> None:
    with pytest.raises((ValueError, TypeError), match=message):
        ca.parallel_env(**kwargs)


@pytest.mark.parametrize("bad", [np.int64(-1), np.int64(9), np.uint8(9), np.int16(12)])
def test_numpy_actions_out_of_range_are_refused_by_name(env: ca.CellularAntsEnv, bad: Any) -> None:
    actions: dict[str, Any] = {a: np.int64(1) for a in env.agents}  # a space's sample() gives these
    actions["robot_3"] = bad
    with pytest.raises(ValueError, match=r"actions\['robot_3'\] must be an integer in 0..8"):
        env.step(actions)


def test_numpy_actions_move_as_python_ints_do() -> None:
    moved = []
    for kind in (int, np.int64, np.uint8):
        env = ca.parallel_env("paper_rect")
        env.reset(seed=0)
        _, _, _, _, infos = env.step({a: kind(5) for a in env.agents})
        moved.append([infos[a]["cell"].tolist() for a in env.agents])
    assert moved[0] == moved[1] == moved[2]
