"""Mixtures of scenarios (one size) and of vector envs (several sizes) for training."""

from __future__ import annotations

import json
import sys
from pathlib import Path

import numpy as np
import pytest

import cellular_ants_env as ca
from cellular_ants_env.layout import FIELD_SIZES
from cellular_ants_env.training.mixture import MixtureVecEnv
from cellular_ants_env.training.vec_env import CellularAntsVecEnv

SIZE_FREE = ["obstacle", "robot", "nest", "pheromone", "heading", "nest_dir", "nest_near", "left_near", "right_near"]


def test_a_list_of_families_draws_from_each_deterministically() -> None:
    env = ca.parallel_env(["rects", "mixed", "dense"])
    names = []
    for k in range(30):
        env.reset(seed=k)
        names.append(env.scenario.name.split("/")[0])
    assert set(names) == {"rects", "mixed", "dense"}
    again = ca.parallel_env(["rects", "mixed", "dense"])
    for k in range(5):
        again.reset(seed=k)
        assert again.scenario.name.split("/")[0] == names[k]


def test_a_mixture_of_two_sizes_is_refused_naming_the_field() -> None:
    with pytest.raises(ValueError, match=r"must share .*'traps' has height=25, 'rects' has 21"):
        ca.parallel_env(["rects", "traps"])
    with pytest.raises(ValueError, match="at least one"):
        ca.parallel_env([])


def test_the_mixture_vec_env_puts_the_slots_of_its_parts_one_after_another() -> None:
    paper = CellularAntsVecEnv(["rects", "ellipses"], n_envs=3, seed=0)
    traps = CellularAntsVecEnv("traps", n_envs=2, seed=1)
    fields = [(name, dict(FIELD_SIZES)[name]) for name in SIZE_FREE]
    mix = MixtureVecEnv([paper, traps], fields)
    assert mix.num_envs == paper.num_envs + traps.num_envs == 30 + 20
    width = sum(k for _, k in fields)
    assert mix.observation_space.shape == (width,)
    obs = mix.reset()
    assert obs.shape == (50, width)
    assert np.all(obs >= mix.observation_space.low) and np.all(obs <= mix.observation_space.high)
    rng = np.random.default_rng(0)
    ended = 0
    for _ in range(120):
        obs, rewards, dones, infos = mix.step(rng.integers(0, 9, size=mix.num_envs))
        assert obs.shape == (50, width) and rewards.shape == dones.shape == (50,) and len(infos) == 50
        for info, done in zip(infos, dones):
            if done:
                ended += 1
                assert info["terminal_observation"].shape == (width,)
    assert ended > 0
    assert mix.action_masks().shape == (50, 9)
    with pytest.raises(ValueError, match="must hold 50 values"):
        mix.step_async(np.zeros(49, dtype=np.int64))


def test_a_seeded_mixture_repeats_itself() -> None:
    def run() -> np.ndarray:
        mix = MixtureVecEnv([CellularAntsVecEnv("mixed", n_envs=2), CellularAntsVecEnv("mazes", n_envs=1)])
        mix.seed(7)
        out = [mix.reset()]
        rng = np.random.default_rng(3)
        for _ in range(20):
            out.append(mix.step(rng.integers(0, 9, size=mix.num_envs))[0])
        return np.stack(out)

    assert np.array_equal(run(), run())


@pytest.mark.slow
@pytest.mark.parametrize("algo", ["ppo", "maskable_ppo"])
def test_train_ppo_on_parts_records_the_fields_it_read(tmp_path: Path, algo: str) -> None:
    sys.path.insert(0, str(Path(__file__).resolve().parents[2] / "baselines"))
    import train_ppo

    config = {
        "parts": [{"scenario": ["rects", "mixed"], "n_envs": 2}, {"scenario": "traps", "n_envs": 1}],
        "fields": SIZE_FREE,
        "rewards": {"formation": 0.1},
        "max_cycles": 30,
        "slot_swaps": True,
        "ppo": {"n_steps": 32, "batch_size": 480, "n_epochs": 1, "net_arch": [16, 16]},
        "eval": {"every_steps": 1500, "family": "mixed", "maps": 1},
        "checkpoint_every_steps": 1500,
    }
    path = tmp_path / "config.json"
    path.write_text(json.dumps(config))
    out = tmp_path / "run"
    assert train_ppo.main(["--config", str(path), "--total-steps", "1500", "--out", str(out), "--algo", algo]) == 0
    meta = json.loads((out / "checkpoint.json").read_text())
    assert [name for name, _ in meta["observation_layout"]] == SIZE_FREE and meta["algorithm"] == algo
    from cellular_ants_env.training.policy import PPOPolicy

    env = ca.parallel_env("large/1000000")  # another size: the policy reads its fields by name
    obs, _ = env.reset(seed=0)
    policy = PPOPolicy(env, path=out / "checkpoint.zip")
    batch = np.stack([obs[a] for a in env.agents])
    actions = policy.act_batch(batch)
    assert actions.shape == (len(env.agents),) and actions.min() >= 0 and actions.max() <= 8
    if algo == "maskable_ppo":  # only moves the robots' own masks allow
        masks = env.layout.action_masks(batch)
        assert all(masks[k, a] == 1 for k, a in enumerate(actions.tolist()))
