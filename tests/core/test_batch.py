"""The leading batch dimension: B environments stepped together equal B stepped alone."""

from __future__ import annotations

import numpy as np

import cellular_ants_env as ca
from cellular_ants_env.backends.grid import GridBackend
from cellular_ants_env.config import EnvConfig


def test_batched_simulation_equals_separate_ones() -> None:
    names = ["paper_dynamic", "moving/1000004", "mixed/1000002"]
    scenarios = [ca.get_scenario(n) for n in names]
    config = EnvConfig(max_cycles=60)
    batch = GridBackend(scenarios, config)
    alone = [GridBackend([s], config) for s in scenarios]
    obs_b = batch.reset(scenarios)
    obs_a = [sim.reset([s]) for sim, s in zip(alone, scenarios)]
    rng = np.random.default_rng(3)
    for _ in range(60):
        for b in range(len(names)):
            assert np.array_equal(obs_b[b], obs_a[b][0])
            assert np.array_equal(batch.state(b), alone[b].state(0))
        actions = rng.integers(0, 9, size=(len(names), scenarios[0].n_robots))
        res_b = batch.step(actions)
        res_a = [sim.step(actions[b : b + 1]) for b, sim in enumerate(alone)]
        obs_b = res_b.observations
        obs_a = [r.observations for r in res_a]
        for b in range(len(names)):
            assert np.allclose(res_b.rewards[b], res_a[b].rewards[0])
            assert np.array_equal(res_b.collided[b], res_a[b].collided[0])
            assert np.array_equal(res_b.terminated[b], res_a[b].terminated[0])
    for b in range(len(names)):
        assert batch.episode_metrics(b) == alone[b].episode_metrics(0)


def test_a_batch_needs_scenarios_of_one_size() -> None:
    import pytest

    with pytest.raises(ValueError, match="has height=70 but the batch.s first scenario .paper_rect. has height=21"):
        GridBackend([ca.get_scenario("paper_rect"), ca.get_scenario("open_70x70_r10")], EnvConfig())


def test_resetting_one_environment_of_a_batch() -> None:
    names = ["paper_dynamic", "moving/1000004", "mixed/1000002"]
    scenarios = [ca.get_scenario(n) for n in names]
    batch = GridBackend(scenarios, EnvConfig(max_cycles=80))
    batch.reset(scenarios)
    rng = np.random.default_rng(0)
    for _ in range(30):
        batch.step(rng.integers(0, 9, size=(3, 10)))
    before = [batch.state(0).copy(), batch.state(2).copy()]
    new = ca.get_scenario("moving/7")
    obs = batch.reset_envs([1], [new])
    assert np.array_equal(batch.state(0), before[0]) and np.array_equal(batch.state(2), before[1])  # untouched
    alone = GridBackend([new], EnvConfig(max_cycles=80))
    assert np.array_equal(obs[1], alone.reset([new])[0])
    for _ in range(40):
        actions = rng.integers(0, 9, size=(3, 10))
        together, single = batch.step(actions), alone.step(actions[1:2])
        assert np.array_equal(together.observations[1], single.observations[0])
        assert np.allclose(together.rewards[1], single.rewards[0])
    assert batch.episode_metrics(1) == alone.episode_metrics(0)
