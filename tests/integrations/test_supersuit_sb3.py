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


@pytest.mark.parametrize("infos", ["fresh", "in_place"])
def test_vec_monitor_episode_keys_stay_on_their_step_in_both_info_modes(infos: str) -> None:
    """At an episode's end SuperSuit writes ``terminal_observation`` into the env's own info
    dicts and VecMonitor writes ``episode`` (into SuperSuit's copies); with ``infos="in_place"``
    the env's dicts are reused, so this checks that neither key shows on a later step or in
    another slot (the dicts are new after the reset that follows the end)."""
    ss = pytest.importorskip("supersuit")
    pytest.importorskip("stable_baselines3")
    from stable_baselines3.common.vec_env import VecMonitor

    env = cellular_ants_env.parallel_env("paper_rect", infos=infos, max_cycles=30)
    vec = VecMonitor(
        ss.concat_vec_envs_v1(ss.pettingzoo_env_to_vec_env_v1(env), 2, num_cpus=0, base_class="stable_baselines3")
    )
    vec.reset()
    rng = np.random.default_rng(0)
    ended = 0
    for _ in range(100):  # three episodes of 30 steps and a bit
        _, _, dones, step_infos = vec.step(rng.integers(0, 9, vec.num_envs))
        for key in ("episode", "terminal_observation"):  # VecMonitor's, and SuperSuit's (written into ours)
            assert np.array_equal(np.array([key in info for info in step_infos]), dones), key
        ended += int(dones.sum())
    assert ended == 3 * vec.num_envs
