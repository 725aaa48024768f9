"""RLlib: ``ParallelPettingZooEnv`` over our env and PPO on the new API stack, one policy shared
by every robot (a local Ray with two CPUs)."""

from __future__ import annotations

import math
from typing import Any

import pytest

import cellular_ants_env

pytestmark = pytest.mark.slow  # starting Ray takes several seconds


def make_env(config: dict[str, Any]) -> Any:
    from ray.rllib.env.wrappers.pettingzoo_env import ParallelPettingZooEnv

    return ParallelPettingZooEnv(cellular_ants_env.parallel_env(config.get("scenario", "mixed")))


def test_rllib_ppo_trains_one_iteration_with_one_shared_policy() -> None:
    ray = pytest.importorskip("ray")
    pytest.importorskip("ray.rllib")
    from ray.rllib.algorithms.ppo import PPOConfig
    from ray.tune.registry import register_env

    register_env("cellular_ants", make_env)
    ray.init(num_cpus=2, include_dashboard=False, log_to_driver=False, ignore_reinit_error=True)
    try:
        config = (
            PPOConfig()
            .environment("cellular_ants", env_config={"scenario": "mixed"})
            .multi_agent(policies={"shared"}, policy_mapping_fn=lambda agent_id, *args, **kwargs: "shared")
            .env_runners(num_env_runners=0)
            .training(train_batch_size_per_learner=400, minibatch_size=200, num_epochs=1)
        )
        algo = config.build_algo()
        result = algo.train()
        runners = result["env_runners"]
        assert runners["num_env_steps_sampled"] >= 400  # four 100-step episodes of mixed at least
        assert runners["num_episodes"] >= 1 and math.isfinite(runners["episode_return_mean"])
        assert runners["episode_len_mean"] <= 100
        algo.stop()
    finally:
        ray.shutdown()
