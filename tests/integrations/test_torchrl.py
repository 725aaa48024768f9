"""TorchRL's ``PettingZooWrapper`` over our ParallelEnv, with its default arguments."""

from __future__ import annotations

from typing import Any

import numpy as np
import pytest

import cellular_ants_env
from cellular_ants_env.policies import CARulePolicy


def test_torchrl_wrapper_with_default_arguments_passes_its_spec_check() -> None:
    pytest.importorskip("torchrl")
    from torchrl.envs import PettingZooWrapper
    from torchrl.envs.utils import check_env_specs

    env = PettingZooWrapper(env=cellular_ants_env.parallel_env("paper_rect"))
    assert env.group_map == {"robot": [f"robot_{i}" for i in range(10)]}
    check_env_specs(env)


@pytest.mark.parametrize("backend", ["grid", "physics"])
def test_a_torchrl_rollout_driven_by_the_ca_rules_runs_to_the_episodes_end(backend: str) -> None:
    torch = pytest.importorskip("torch")
    pytest.importorskip("torchrl")
    from torchrl.envs import PettingZooWrapper

    scenario = "paper_rect" if backend == "grid" else "webots_rect"
    base = cellular_ants_env.parallel_env(scenario, backend=backend)
    env = PettingZooWrapper(env=base)
    rules = CARulePolicy(base, seed=0)

    def act(td: Any) -> Any:
        observations = td["robot", "observation"].numpy()
        td["robot", "action"] = torch.as_tensor(rules.act_batch(observations), dtype=torch.int64)
        return td

    env.set_seed(0)
    rollout = env.rollout(max_steps=500, policy=act, break_when_any_done=True)
    steps = rollout.batch_size[0]
    metrics = base.episode_metrics()
    arrivals = base.arrival_steps()
    assert metrics["success"] and steps == metrics["makespan"] == max(arrivals)
    assert min(arrivals) < steps  # robots arrived before the end and the rollout went on
    assert rollout["next", "done"][-1].all() and not rollout["next", "done"][:-1].any()
    assert rollout["next", "robot", "terminated"][-1].all()
    rewards = rollout["next", "robot", "reward"].numpy()
    assert np.isfinite(rewards).all() and rewards.sum() > 0
    masks = rollout["robot", "action_mask"].numpy()
    assert masks[:, :, 0].all()  # stay is always allowed


def test_the_global_state_reaches_torchrl_as_the_state_key() -> None:
    """``return_state=True`` over ``state_format="global"``: the wrapper's ``state`` is the env's
    global state vector at every step, with the bounds of its ``state_space``."""
    torch = pytest.importorskip("torch")
    pytest.importorskip("torchrl")
    from torchrl.envs import PettingZooWrapper
    from torchrl.envs.utils import check_env_specs

    base = cellular_ants_env.parallel_env("paper_dynamic", state_format="global")
    env = PettingZooWrapper(env=base, return_state=True)
    check_env_specs(env)
    assert env.observation_spec["state"].shape == base.state_space.shape
    rules = CARulePolicy(base, seed=0)
    seen: list[np.ndarray] = []

    def act(td: Any) -> Any:
        seen.append(base.state())
        observations = td["robot", "observation"].numpy()
        td["robot", "action"] = torch.as_tensor(rules.act_batch(observations), dtype=torch.int64)
        return td

    env.set_seed(0)
    rollout = env.rollout(max_steps=30, policy=act)
    states = rollout["state"].numpy()
    assert states.shape == (30, *base.state_space.shape) and states.dtype == np.float32
    np.testing.assert_array_equal(states, np.stack(seen))
    assert states[-1, 0] == 29  # the step count
