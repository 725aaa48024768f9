"""The physics backend through the env: API, determinism, no leaks, contacts, errors."""

from __future__ import annotations

import gc
import json
import subprocess
import sys
import weakref
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from pettingzoo.test import api_test, parallel_api_test, parallel_seed_test

import cellular_ants_env as ca
from cellular_ants_env.backends.physics.backend import PHYSICS_METRICS
from cellular_ants_env.backends.physics.epuck import RADIUS
from cellular_ants_env.policies import CARulePolicy
from cellular_ants_env.render.frames import GROUP_COLOURS
from cellular_ants_env.rollout import rollout

ROOT = str(Path(__file__).resolve().parents[2])


def physics_env(scenario: str = "paper_rect", **kwargs: Any) -> ca.CellularAntsEnv:
    return ca.parallel_env(scenario, backend="physics", **kwargs)


@pytest.mark.parametrize("on_arrival", ["stay", "leave"])
def test_parallel_api_and_seed_tests(on_arrival: str) -> None:
    parallel_api_test(physics_env(max_cycles=40, on_arrival=on_arrival), num_cycles=40)
    parallel_seed_test(lambda: physics_env("paper_dynamic", max_cycles=30, on_arrival=on_arrival), num_cycles=30)


@pytest.mark.parametrize("on_arrival", ["stay", "leave"])
def test_aec_form_on_bodies(on_arrival: str) -> None:
    api_test(ca.env("paper_rect", backend="physics", max_cycles=15, on_arrival=on_arrival), num_cycles=15)


@pytest.mark.parametrize("on_arrival", ["stay", "leave"])
def test_the_ca_rules_bring_bodies_home_in_both_modes(on_arrival: str) -> None:
    env = physics_env("webots_rect", on_arrival=on_arrival)
    record = rollout(env, CARulePolicy(env, seed=0), 0)
    assert record.metrics["success"] and record.metrics["obstacle_contacts"] == 0
    assert all(t > 0 for g in record.groups for t in g.arrival_steps)


def test_the_vector_env_says_it_batches_the_grid_only() -> None:
    pytest.importorskip("stable_baselines3")
    from cellular_ants_env.training.vec_env import CellularAntsVecEnv

    with pytest.raises(
        ValueError,
        match=r"backend: CellularAntsVecEnv batches environments, which backend .physics. cannot \(allowed: .grid.\)",
    ):
        CellularAntsVecEnv("paper_rect", n_envs=2, backend="physics")


def test_spaces_and_layout_are_the_grid_backends() -> None:
    grid, body = ca.parallel_env("paper_rect"), physics_env()
    assert grid.observation_space("robot_0") == body.observation_space("robot_0")
    assert grid.action_space("robot_0") == body.action_space("robot_0")
    obs, infos = body.reset(seed=1)
    for agent, o in obs.items():
        assert o.dtype == np.float32 and body.observation_space(agent).contains(o)
    pose, true = infos["robot_0"]["pose"], infos["robot_0"]["true_cells"]
    assert len(pose) == 3 and len(true) == 9 and true[4] == 2
    assert infos["robot_5"]["pose"].tolist() == [-1.0, -1.0, 0.0] and infos["robot_5"]["waiting"]  # off the arena


def random_episode(scenario: str, seed: int, steps: int) -> dict[str, Any]:
    """Poses after every step and all observations of an episode with random actions."""
    env = physics_env(scenario, max_cycles=steps)
    obs, _ = env.reset(seed=seed)
    rng = np.random.default_rng(seed)
    poses, seen = [], []
    while env.agents:
        obs, *_ = env.step({a: int(rng.integers(0, 9)) for a in env.agents})
        poses.append(np.nan_to_num(env.simulation.poses(), nan=-1.0).tolist())
        seen.append({a: o.tolist() for a, o in obs.items()})
    return {"poses": poses, "observations": seen, "metrics": env.episode_metrics()}


def ca_episode(scenario: str, seed: int) -> dict[str, Any]:
    env = physics_env(scenario)
    record = rollout(env, CARulePolicy(env, seed=seed), seed)
    return {"poses": np.nan_to_num(env.simulation.poses(), nan=-1.0).tolist(), "metrics": record.metrics}


FRESH = """
import json, sys
sys.path.insert(0, {root!r})
from tests.physics.test_backend import ca_episode, random_episode
print(json.dumps([random_episode("paper_rect", 4, 25), ca_episode("webots_dynamic", 2)]))
"""


@pytest.mark.slow
def test_same_seed_same_bodies_in_process_and_in_a_fresh_process() -> None:
    first = [random_episode("paper_rect", 4, 25), ca_episode("webots_dynamic", 2)]
    again = [random_episode("paper_rect", 4, 25), ca_episode("webots_dynamic", 2)]
    assert first == again  # positions bit-identical (floats compared exactly)
    out = subprocess.run(
        [sys.executable, "-c", FRESH.format(root=ROOT)], capture_output=True, text=True, check=True
    ).stdout
    assert json.loads(out) == json.loads(json.dumps(first))
    assert random_episode("paper_rect", 5, 25)["poses"] != first[0]["poses"]


@pytest.mark.parametrize("scenario", ["webots_rect", "webots_circle", "webots_dynamic"])
def test_ca_rules_bring_every_epuck_home_without_touching_an_obstacle(scenario: str) -> None:
    metrics = ca_episode(scenario, 0)["metrics"]
    assert metrics["success"] and metrics["obstacle_contacts"] == 0
    assert set(PHYSICS_METRICS) <= set(metrics) and metrics["cell_mm"] == 20.0
    assert 0.0 <= metrics["sensor_error_rate"] < 0.05


@pytest.mark.slow
def test_wait_on_line_keeps_an_early_leaver_out_of_its_neighbours_way_on_bodies() -> None:
    """``leave_nearer`` lets a robot leave the rectangle's wall at its corner; without
    ``wait_on_line`` it waits there for its neighbour still going round, and on bodies blocks it
    (the neighbour turns back, the run ends with robots away from home)."""
    results = {}
    for without in ((), ("wait_on_line",)):
        env = physics_env("webots_rect")
        results[without] = rollout(env, CARulePolicy(env, seed=0, without=without), 0).metrics["success"]
    assert results == {(): True, ("wait_on_line",): False}


@pytest.mark.slow
def test_level_arrival_brings_webots_dynamics_second_subgroup_home_on_one_step() -> None:
    """On bodies one robot of the second subgroup goes round the moving obstacle and comes back
    level in the line but six cells beside its nest; without ``level_arrival`` its neighbours,
    three cells from theirs, go on and arrive three steps before it."""
    together = {}
    for without in ((), ("level_arrival",)):
        env = physics_env("webots_dynamic")
        record = rollout(env, CARulePolicy(env, seed=0, without=without), 0)
        assert record.metrics["success"]
        together[without] = [g.arrived_together for g in record.groups]
    assert together == {(): [True, True], ("level_arrival",): [True, False]}


@pytest.mark.slow
def test_no_leak_across_a_thousand_resets() -> None:
    env = physics_env("paper_rect")
    env.reset(seed=0)
    first = env.simulation.arena
    counts = first.counts()
    space_ref = weakref.ref(first.space)
    del first
    for seed in range(1000):
        env.reset(seed=seed)
        assert env.simulation.arena.counts() == counts
    gc.collect()
    assert space_ref() is None  # old spaces are freed
    # after all those resets a contact is still counted exactly once (no handler registered twice)
    env.step(dict.fromkeys(env.agents, 1))  # group 0 north, into the frame
    assert env.episode_metrics()["obstacle_contacts"] == 5


def test_bodies_never_overlap_and_contacts_are_counted() -> None:
    env = physics_env("paper_rect", max_cycles=30)
    env.reset(seed=0)
    rng = np.random.default_rng(0)
    hits = 0
    while env.agents:
        _, _, _, _, infos = env.step({a: int(rng.integers(0, 9)) for a in env.agents})
        pose = env.simulation.poses()
        inside = np.isfinite(pose[:, 0])
        xy = pose[inside, :2]
        gap = np.hypot(*(xy[:, None] - xy[None]).transpose(2, 0, 1)) + np.eye(len(xy)) * 1e9
        assert gap.min() > 2 * RADIUS - 1.0
        hits += sum(info["collided"] for info in infos.values())
    metrics = env.episode_metrics()
    assert hits > 0 and metrics["collisions"] == metrics["obstacle_contacts"] + metrics["robot_contacts"] > 0


def test_driving_into_the_frame_is_a_contact_with_its_penalty() -> None:
    env = physics_env("paper_rect")
    env.reset(seed=0)
    _, rewards, _, _, infos = env.step(dict.fromkeys(env.agents, 1))  # all north, into the frame
    group0 = [f"robot_{i}" for i in range(5)]  # group 1 waits off the arena
    assert all(infos[a]["collided"] for a in group0) and not any(infos[a]["collided"] for a in env.agents[5:])
    assert env.episode_metrics()["obstacle_contacts"] == 5
    assert all(rewards[a] < 0 for a in group0)


def test_a_nan_names_the_robot_and_the_step() -> None:
    env = physics_env("paper_rect")
    env.reset(seed=0)
    env.simulation.arena.robots[3].position = (float("nan"), 40.0)
    with pytest.raises(FloatingPointError, match=r"robot_3 .* step 0"):
        env.step(dict.fromkeys(env.agents, 5))


def test_any_grid_scenario_runs_on_bodies() -> None:
    env = physics_env("rects/1000000", max_cycles=5)
    rollout(env, CARulePolicy(env, seed=0), 0)
    assert env.episode_metrics()["cell_mm"] >= 74  # nests one row apart need big cells


@pytest.mark.parametrize(
    ("physics", "message"),
    [
        ({"cell_mm": 30}, r"physics.cell_mm=30.0 is too small .* allowed: >= 78"),
        ({"cell_mm": 5}, r"physics.cell_mm must be >= 10"),
        ({"dt": 0.5}, r"physics.dt must be <= 0.05"),
        ({"ir_noise": 1}, r"physics.ir_noise must be one of True, False"),
        ({"warp": 9}, r"physics: unknown field\(s\) warp; allowed: cell_mm"),
    ],
)
def test_bad_physics_options_name_the_field(physics: dict[str, Any], message: str) -> None:
    with pytest.raises(ValueError, match=message):
        physics_env(physics=physics).reset(seed=0)


def test_the_frame_shows_the_bodies() -> None:
    env = physics_env("webots_rect", render_mode="rgb_array", physics={"render_rays": True})
    env.reset(seed=0)
    frame = env.render()
    assert isinstance(frame, np.ndarray) and frame.shape == (630, 630, 3)
    x, y, _ = env.simulation.poses()[0]
    px = 630 / 1400  # pixels per mm
    assert tuple(frame[int(y * px) + 4, int(x * px) + 4]) == GROUP_COLOURS[0]


def test_cell_length_and_static_geometry_of_a_scenario() -> None:
    from cellular_ants_env.backends.physics.embodiment import required_cell_mm, resolve_cell_mm, static_geometry
    from cellular_ants_env.config import PhysicsOptions

    paper, webots = ca.get_scenario("paper_ellipse"), ca.get_scenario("webots_circle")
    assert required_cell_mm(paper, 4.0) == pytest.approx(78.0)  # the subgroups' nests are one row apart
    assert resolve_cell_mm(webots, PhysicsOptions()) == 20.0  # 14-cell spacing: the paper's 2 cm lattice
    boxes, ellipses = static_geometry(webots, 20.0)
    assert not boxes.any()
    assert ellipses.tolist() == [[710.0, 710.0, 130.0, 130.0]]  # the circle through its cells' outer edges
    boxes, ellipses = static_geometry(paper, 78.0)  # cells too long for the IR range: obstacles from cells
    assert len(ellipses) == 0 and np.array_equal(boxes, paper.static_mask)
