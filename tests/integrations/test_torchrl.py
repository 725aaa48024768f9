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


def test_the_batched_torchrl_env_passes_its_spec_check_and_names_bad_options() -> None:
    torch = pytest.importorskip("torch")
    pytest.importorskip("torchrl")
    from torchrl.envs.utils import check_env_specs

    from cellular_ants_env.integrations.torchrl_env import CellularAntsTorchEnv

    env = CellularAntsTorchEnv("mazes", n_envs=3, seed=0)
    check_env_specs(env)
    td = env.reset()
    assert td["robot", "observation"].shape == (3, 10, env.layout.size)
    assert td["robot", "action_mask"].dtype == torch.bool and td["state"].shape == (3, env.state_layout.size)
    with pytest.raises(ValueError, match="on_arrival.*'stay'"):
        CellularAntsTorchEnv("paper_rect", n_envs=2, on_arrival="leave")
    with pytest.raises(ValueError, match="backend.*'grid'"):
        CellularAntsTorchEnv("webots_rect", n_envs=2, backend="physics")
    with pytest.raises(ValueError, match="n_envs"):
        CellularAntsTorchEnv("paper_rect", n_envs=0)


def play_alone(scenario: Any) -> tuple[dict[str, Any], np.ndarray]:
    """The ParallelEnv's episode of ``scenario`` under the CA rules: its metrics and returns."""
    base = cellular_ants_env.parallel_env(scenario)
    obs, _ = base.reset(seed=0)
    rules = CARulePolicy(base, seed=0)
    returns = np.zeros(base.max_num_agents)
    while base.agents:
        obs, rewards, *_ = base.step(rules.act(obs))
        returns += [rewards[a] for a in base.possible_agents]
    return base.episode_metrics(), returns


def test_the_batched_torchrl_env_plays_the_parallel_envs_episodes() -> None:
    """Three environments of a family, each driven by its own CA-rule policy: each episode is
    exactly the ParallelEnv's on the same map (metrics and every robot's return), and an
    environment that ends is reset alone (a new map) while the others go on."""
    torch = pytest.importorskip("torch")
    pytest.importorskip("torchrl")
    from cellular_ants_env.integrations.torchrl_env import CellularAntsTorchEnv

    env = CellularAntsTorchEnv("mixed", n_envs=3, seed=0)
    base = cellular_ants_env.parallel_env(env.scenarios[0])
    policies = [CARulePolicy(base, seed=0) for _ in range(3)]
    td = env.reset()
    returns = np.zeros((3, env.n_robots))
    episodes: list[tuple[Any, dict[str, Any], np.ndarray, int]] = []
    for step in range(400):
        observations = td["robot", "observation"].numpy()
        actions = np.stack([p.act_batch(observations[b]) for b, p in enumerate(policies)])
        td["robot", "action"] = torch.as_tensor(actions)
        td = env.step(td)
        returns += td["next", "robot", "reward"].numpy()[..., 0]
        done = td["next", "done"].numpy()[:, 0]
        for b in np.flatnonzero(done):
            episodes.append((env.scenarios[b], env.episode_metrics(int(b)), returns[b].copy(), step))
            assert td["next", "terminated"][b, 0] == episodes[-1][1]["success"]
            returns[b] = 0.0
            policies[b].reset()
        td = step_and_reset(env, td)
    ends = sorted({e[3] for e in episodes})
    assert len(episodes) >= 4 and len(ends) >= 3  # episodes ended at different steps
    for scenario, metrics, got, _ in episodes:
        expected, expected_returns = play_alone(scenario)
        assert metrics == expected
        np.testing.assert_allclose(got, expected_returns, rtol=1e-6, atol=1e-5)


def step_and_reset(env: Any, td: Any) -> Any:
    """The next step's tensordict, the environments that ended reset (TorchRL's own way)."""
    from torchrl.envs.utils import step_mdp

    nxt = step_mdp(td)
    if nxt["done"].any():
        nxt = env.reset(nxt.set("_reset", nxt["done"].clone()))
    return nxt
