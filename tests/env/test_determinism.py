"""Same seed and actions give the same episode: in one process and in a fresh one."""

from __future__ import annotations

import json
import subprocess
import sys
from typing import Any

import numpy as np

import cellular_ants_env as ca

RUN = """
import json, sys
import numpy as np
import cellular_ants_env as ca
sys.path.insert(0, {root!r})
from tests.env.test_determinism import record_episode
print(json.dumps(record_episode({scenario!r}, 11)))
"""


def record_episode(scenario: str, seed: int) -> dict[str, Any]:
    """Everything an episode returns, as JSON-friendly data (random actions from ``seed``)."""
    env = ca.parallel_env(scenario)
    obs, infos = env.reset(seed=seed)
    rng = np.random.default_rng(seed)
    steps: list[Any] = [[{a: o.tolist() for a, o in obs.items()}, infos]]
    states = [env.state().tolist()]
    while env.agents:
        actions = {a: int(rng.integers(0, 9)) for a in env.agents}
        out = env.step(actions)
        steps.append([{a: o.tolist() for a, o in out[0].items()}, *out[1:]])
        states.append(env.state().tolist())
    return json.loads(json.dumps({"steps": steps, "states": states}, default=lambda a: np.asarray(a).tolist()))


def test_same_seed_same_episode_in_process() -> None:
    for scenario in ("paper_dynamic", "mixed"):
        assert record_episode(scenario, 5) == record_episode(scenario, 5)
    assert record_episode("paper_rect", 5) != record_episode("paper_rect", 6)


def test_same_seed_same_episode_in_a_fresh_process() -> None:
    from pathlib import Path

    root = str(Path(__file__).resolve().parents[2])
    for scenario in ("paper_dynamic", "moving"):
        code = RUN.format(root=root, scenario=scenario)
        out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True, cwd=root)
        assert json.loads(out.stdout) == record_episode(scenario, 11)


def test_observations_are_fresh_arrays_not_views_of_the_state() -> None:
    env = ca.parallel_env("paper_rect")
    obs, _ = env.reset(seed=0)
    before = env.state().copy()
    for o in obs.values():
        o[:] = 99.0  # a careless user writes into observations
    obs2, *_ = env.step(dict.fromkeys(env.agents, 0))
    assert np.array_equal(env.state(), before)
    assert not any(
        np.shares_memory(obs2["robot_0"], arr) for arr in vars(env.world).values() if isinstance(arr, np.ndarray)
    )
    assert obs2["robot_0"].max() < 99.0
