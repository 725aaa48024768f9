"""Every registered backend keeps the same contract: the ``Backend`` protocol whole, PettingZoo's
API tests, determinism in one process and in a fresh one, the infos contract, the robot facts
the env reads, and the golden values of the rules both backends share."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from pettingzoo.test import api_test, parallel_api_test

import cellular_ants_env as ca
from cellular_ants_env.backends import BACKEND_NAMES, Backend, backend_class
from cellular_ants_env.env.parallel import INFO_KEYS
from cellular_ants_env.types import ACTIVE, WAITING

ROOT = Path(__file__).resolve().parents[2]
SCENARIO = "paper_rect"
STEPS = 25  # physics steps are slow: a short episode
RUN = """
import json, sys
sys.path.insert(0, {root!r})
from tests.env.test_backend_conformance import record
print(json.dumps(record({backend!r}, 3)))
"""

pytestmark = pytest.mark.parametrize("backend", BACKEND_NAMES)


def make(backend: str, **options: Any) -> ca.CellularAntsEnv:
    return ca.parallel_env(SCENARIO, backend=backend, max_cycles=STEPS, **options)


def record(backend: str, seed: int) -> Any:
    """Everything a short episode of random actions returns, as JSON data."""
    env = make(backend)
    obs, infos = env.reset(seed=seed)
    rng = np.random.default_rng(seed)
    steps: list[Any] = [[{a: o.tolist() for a, o in obs.items()}, infos, env.state().tolist()]]
    while env.agents:
        out = env.step({a: int(rng.integers(0, 9)) for a in env.agents})
        steps.append([{a: o.tolist() for a, o in out[0].items()}, *out[1:], env.state().tolist()])
    steps.append(env.episode_metrics())
    return json.loads(json.dumps(steps, default=lambda a: np.asarray(a).tolist()))


def test_the_class_has_every_member_of_the_protocol(backend: str) -> None:
    cls = backend_class(backend)
    members = {m for m in dir(Backend) if not m.startswith("_")} | set(Backend.__annotations__)
    env = make(backend)
    missing = sorted(m for m in members if not hasattr(cls, m) and not hasattr(env.simulation, m))
    assert not missing
    assert "world" not in Backend.__annotations__  # the env layer never needs a World


def test_pettingzoo_api_tests(backend: str) -> None:
    parallel_api_test(make(backend), num_cycles=STEPS)
    api_test(ca.env(SCENARIO, backend=backend, max_cycles=STEPS), num_cycles=STEPS)


def test_same_seed_same_episode_in_process_and_in_a_fresh_one(backend: str) -> None:
    first = record(backend, 3)
    assert record(backend, 3) == first
    assert record(backend, 4) != first
    code = RUN.format(root=str(ROOT), backend=backend)
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True, cwd=ROOT)
    assert json.loads(out.stdout) == first


def test_infos_and_facts_agree_on_every_step(backend: str) -> None:
    env = make(backend)
    _, infos = env.reset(seed=1)
    sim = env.simulation
    extra = set(sim.info_keys)
    rng = np.random.default_rng(1)
    last_versions = sim.versions()
    while True:
        facts = sim.facts(0)
        width = env.scenario.width + 2
        for i, agent in enumerate(env.agents):
            info = infos[agent]
            assert set(info) == set(INFO_KEYS) | extra, agent
            waiting = facts.status[i] == WAITING
            cell = (-1, -1) if waiting else divmod(int(facts.cell[i]), width)
            assert tuple(info["cell"]) == ((-1, -1) if waiting else (cell[0] - 1, cell[1] - 1)), agent
            if not waiting:
                assert tuple(facts.robot_rc[i]) == tuple(info["cell"]), agent
            assert info["slot"] == facts.slot[i] and info["group"] == facts.group[i], agent
            assert info["waiting"] == waiting and info["arrived"] == (facts.status[i] not in (WAITING, ACTIVE))
            assert not info["action_mask"].flags.writeable and info["action_mask"][0] == 1
        versions = sim.versions()
        assert versions[0] >= last_versions[0] and versions[1] >= last_versions[1]
        last_versions = versions
        if not env.agents:
            break
        _, _, _, _, infos = env.step({a: int(rng.integers(0, 9)) for a in env.agents})
    assert env.arrival_steps() == facts.arrival_step.tolist()


def test_golden_reward_of_a_robot_that_stays(backend: str) -> None:
    # one robot alone, staying: no progress, no collision, no formation pair: the step cost only
    scenario = ca.Scenario(name="alone", height=6, width=6, starts=((1, 1),), nests=(((4, 4),),), max_steps=10)
    env = ca.parallel_env(scenario, backend=backend)
    env.reset(seed=0)
    _, rewards, terminations, truncations, infos = env.step({"robot_0": 0})
    assert rewards == {"robot_0": pytest.approx(-0.01, abs=1e-12)}
    assert terminations == {"robot_0": False} and truncations == {"robot_0": False}
    assert not infos["robot_0"]["collided"]
    assert env.episode_metrics()["steps"] == 1 and env.episode_metrics()["swaps"] == 0
