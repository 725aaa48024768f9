"""SuperSuit's PettingZoo -> vector env route into stable-baselines3 PPO (PettingZoo's own SB3
tutorial), on our env with its default arguments: no black_death wrapper."""

from __future__ import annotations

import numpy as np
import pytest

import cellular_ants_env


@pytest.mark.slow  # trains SB3 PPO for a few thousand steps
def test_supersuit_vector_env_trains_sb3_ppo_through_whole_episodes() -> None:
    ss = pytest.importorskip("supersuit")
    pytest.importorskip("stable_baselines3")
    from stable_baselines3 import PPO
    from stable_baselines3.common.vec_env import VecMonitor

    env = cellular_ants_env.parallel_env("mixed")  # a new training map at every reset
    vec = ss.pettingzoo_env_to_vec_env_v1(env)
    vec = ss.concat_vec_envs_v1(vec, 2, num_cpus=0, base_class="stable_baselines3")
    vec = VecMonitor(vec)
    assert vec.num_envs == 2 * 10  # one slot per robot
    model = PPO("MlpPolicy", vec, n_steps=128, batch_size=256, n_epochs=1, device="cpu", verbose=0)
    model.learn(total_timesteps=2 * 128 * vec.num_envs)  # two rollouts, logs dumped after each
    assert model.num_timesteps == 2 * 128 * vec.num_envs
    episodes = list(model.ep_info_buffer)  # one per robot and episode (every robot stays to the end)
    assert len(episodes) >= 2 * vec.num_envs
    assert all(np.isfinite(e["r"]) and 1 <= e["l"] <= 100 for e in episodes)  # mixed: at most 100 steps
    assert all(np.isfinite(p.detach().numpy()).all() for p in model.policy.parameters())
