"""Tianshou 2's ``PettingZooEnv`` over our AEC form, collected by a ``Collector`` (turn-based:
one algorithm per robot, here Tianshou's masked random one)."""

from __future__ import annotations

from typing import Any

import numpy as np
import pytest

import cellular_ants_env


def collect_one_episode(scenario: Any, **options: Any) -> tuple[Any, Any]:
    pytest.importorskip("tianshou")
    from tianshou.algorithm.multiagent.marl import MultiAgentOffPolicyAlgorithm
    from tianshou.algorithm.random import MARLRandomDiscreteMaskedOffPolicyAlgorithm
    from tianshou.data import Collector, VectorReplayBuffer
    from tianshou.env import DummyVectorEnv, PettingZooEnv

    def make() -> PettingZooEnv:
        return PettingZooEnv(cellular_ants_env.env(scenario, **options))

    env = make()
    algorithms = [MARLRandomDiscreteMaskedOffPolicyAlgorithm(env.action_space) for _ in env.agents]
    algorithm = MultiAgentOffPolicyAlgorithm(algorithms=algorithms, env=env)
    collector = Collector(algorithm, DummyVectorEnv([make]), VectorReplayBuffer(5000, 1))
    collector.reset()
    np.random.seed(0)  # noqa: NPY002 (Tianshou's random policy draws from numpy's global generator)
    return collector.collect(n_episode=1), collector.buffer


@pytest.mark.slow  # about 9 s: Tianshou's collector steps the AEC env agent by agent
def test_tianshou_collects_a_whole_episode_of_our_aec_env() -> None:
    stats, buffer = collect_one_episode("paper_rect")
    assert stats.n_collected_episodes == 1
    assert stats.n_collected_steps == 100 * 10  # 100 steps, a turn for each of the 10 robots
    assert np.isfinite(stats.returns).all()
    assert {"cell", "nest", "waiting", "arrived", "action_mask"} <= set(buffer.info.keys())


@pytest.mark.slow  # Tianshou's collector steps the AEC env agent by agent (several seconds)
def test_tianshou_goes_on_after_robots_arrive() -> None:
    small = cellular_ants_env.Scenario.from_ascii("S.S\n...\nN.N", n_groups=2, release_interval=2, max_steps=60)
    stats, buffer = collect_one_episode(small)
    assert stats.n_collected_episodes == 1 and stats.n_collected_steps % 4 == 0  # whole steps of 4 robots
    arrived = buffer.info["arrived"][: stats.n_collected_steps]
    assert arrived.any() and not arrived.all()  # some robots arrived while the episode went on


@pytest.mark.slow  # Tianshou's collector steps the AEC env agent by agent (several seconds)
def test_tianshou_reads_the_masks_of_dict_observations_and_its_masked_algorithm_obeys_them() -> None:
    stats, buffer = collect_one_episode("paper_rect", observation_format="dict")
    n = stats.n_collected_steps
    assert stats.n_collected_episodes == 1 and n == 100 * 10
    masks, actions = np.asarray(buffer.obs.mask[:n]), np.asarray(buffer.act[:n])
    assert masks.shape == (n, 9) and (masks.sum(axis=1) < 9).any()  # the env's masks, not all-True ones
    assert int((~masks[np.arange(n), actions].astype(bool)).sum()) == 0  # no forbidden move chosen
    # with the default Box observations Tianshou sees no mask: every action is legal to it
    _, plain = collect_one_episode("paper_rect")
    assert np.asarray(plain.obs.mask[:n]).all()
