"""The SB3 vector env: slot bookkeeping, equality with ParallelEnvs, PPO determinism."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("stable_baselines3")

import cellular_ants_env as ca
from cellular_ants_env.training.vec_env import CellularAntsVecEnv

MAP = """
S.S
...
...
N.N
"""


def test_slots_across_release_arrival_and_reset() -> None:
    scenario = ca.Scenario.from_ascii(MAP, n_groups=2, release_interval=2, max_steps=20)
    env = CellularAntsVecEnv(scenario, n_envs=2, seed=0)
    layout = env.layout
    obs = env.reset()
    assert obs.shape == (2 * 4, layout.size)
    waiting = layout.get(obs, "waiting")[:, 0]
    assert waiting.tolist() == [0, 0, 1, 1] * 2  # robots 2, 3 (group 1) wait off-grid
    south = np.full(8, 5)
    obs, rewards, dones, _ = env.step(south)
    assert rewards[[2, 3, 6, 7]].tolist() == [0, 0, 0, 0] and not dones.any()
    assert (rewards[[0, 1, 4, 5]] > 0).all()  # progress toward the nest
    obs, rewards, dones, _ = env.step(south)  # group 1 is released at step 2
    assert layout.get(obs, "waiting")[:, 0].tolist() == [0] * 8
    obs, rewards, dones, _ = env.step(south)  # group 0 arrives (nests in row 3)
    assert layout.get(obs, "arrived")[[0, 1], 0].tolist() == [1, 1] and rewards[0] > 1.0
    obs, rewards, dones, infos = env.step(south)  # group 1 arrives (its nests in row 2): the end
    assert rewards[[0, 1]].tolist() == [0.0, 0.0]  # arrived earlier: absorbing, no reward
    assert rewards[2] > 1.0
    assert dones.all()
    for info in infos:
        assert info["TimeLimit.truncated"] is False  # every robot home
        assert layout.get(info["terminal_observation"], "arrived")[0] == 1
    assert infos[0]["cellular_ants"]["success"] and "cellular_ants" not in infos[1]
    assert layout.get(obs, "waiting")[:, 0].tolist() == [0, 0, 1, 1] * 2  # reset together


def test_equal_to_parallel_envs_stepped_one_by_one() -> None:
    names = "paper_dynamic"
    vec = CellularAntsVecEnv(names, n_envs=3, seed=0)
    envs = [ca.parallel_env(names) for _ in range(3)]
    obs_vec = vec.reset()
    obs_par = [e.reset(seed=s)[0] for s, e in enumerate(envs)]
    rng = np.random.default_rng(0)
    n = vec.n_robots
    for _ in range(60):
        actions = rng.integers(0, 9, size=vec.num_envs)
        for b, (env, obs) in enumerate(zip(envs, obs_par)):
            for i, agent in enumerate(env.possible_agents):
                if agent in obs:
                    assert np.array_equal(obs_vec[b * n + i], obs[agent]), (b, agent)
        if any(not e.agents for e in envs):
            break
        obs_vec, rewards, dones, _ = vec.step(actions)
        assert not dones.any()
        for b, env in enumerate(envs):
            out = env.step({a: int(actions[b * n + int(a.split("_")[1])]) for a in env.agents})
            obs_par[b] = out[0]
            for agent, reward in out[1].items():
                assert rewards[b * n + int(agent.split("_")[1])] == pytest.approx(reward, abs=1e-5)


def test_action_masks_allow_only_free_moves() -> None:
    vec = CellularAntsVecEnv("paper_rect", n_envs=2, seed=0)
    vec.reset()
    masks = vec.action_masks()
    assert masks.shape == (20, 9) and masks[:, 0].all()
    assert not masks[0, 1]  # robot 0 is in the first row: north is the frame
    assert not masks[5:10, 1:].any()  # group 1 waits: only "stay"


def test_bad_actions_are_rejected() -> None:
    vec = CellularAntsVecEnv("paper_rect", n_envs=2, seed=0)
    vec.reset()
    with pytest.raises(ValueError, match="must hold 20 integers"):
        vec.step(np.zeros(3, dtype=np.int64))
    with pytest.raises(ValueError, match=r"integers in 0..8"):
        vec.step(np.full(20, 9))


@pytest.mark.slow
def test_ppo_is_deterministic_and_its_checkpoint_reloads(tmp_path: Path) -> None:
    torch = pytest.importorskip("torch")
    from stable_baselines3 import PPO
    from stable_baselines3.common.vec_env import VecMonitor

    def train(seed: int) -> PPO:
        env = VecMonitor(CellularAntsVecEnv("paper_rect", n_envs=2, seed=seed))
        model = PPO("MlpPolicy", env, seed=seed, n_steps=64, batch_size=320, n_epochs=2, device="cpu")
        model.learn(total_timesteps=2 * 10 * 64 * 2)  # 128 steps: one 100-step episode ends
        return model

    first, second = train(7), train(7)
    flat = [torch.cat([p.detach().flatten() for p in m.policy.parameters()]) for m in (first, second)]
    assert torch.equal(flat[0], flat[1]) and torch.isfinite(flat[0]).all()
    assert len(first.ep_info_buffer) > 0  # VecMonitor saw whole episodes
    path = tmp_path / "ppo.zip"
    first.save(path)
    loaded = PPO.load(path, device="cpu")
    obs = CellularAntsVecEnv("paper_rect", n_envs=1, seed=3).reset()
    assert np.array_equal(first.predict(obs, deterministic=True)[0], loaded.predict(obs, deterministic=True)[0])


def test_training_script_smoke_and_resume(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    import json
    import sys

    sys.path.insert(0, str(Path(__file__).resolve().parents[2] / "baselines"))
    import train_ppo

    config = {
        "scenario": "mixed",
        "n_envs": 2,
        "max_cycles": 30,
        "slot_swaps": False,
        "ppo": {
            "learning_rate": 0.0003,
            "n_steps": 32,
            "batch_size": 320,
            "n_epochs": 1,
            "gamma": 0.97,
            "gae_lambda": 0.95,
            "clip_range": 0.2,
            "ent_coef": 0.01,
            "vf_coef": 0.5,
            "net_arch": [16, 16],
        },
        "eval": {"every_steps": 1280, "family": "mixed", "maps": 1},
        "checkpoint_every_steps": 640,
    }
    path = tmp_path / "config.json"
    path.write_text(json.dumps(config))
    out = tmp_path / "run"
    assert train_ppo.main(["--config", str(path), "--total-steps", "1280", "--out", str(out)]) == 0
    meta = json.loads((out / "checkpoint.json").read_text())
    assert meta["steps"] >= 1280 and meta["seed"] == 0 and "cellular_ants_env" in meta["versions"]
    curve = [json.loads(x) for x in (out / "curve.jsonl").read_text().splitlines()]
    assert curve and 0.0 <= curve[-1]["robots_home"] <= 1.0
    assert (out / "best.zip").exists()
    capsys.readouterr()
    assert train_ppo.main(["--config", str(path), "--total-steps", "1280", "--out", str(out), "--resume"]) == 0
    assert json.loads((out / "checkpoint.json").read_text())["steps"] >= 2560  # continued, not restarted
    captured = capsys.readouterr()
    bars = [part for part in captured.err.replace("\n", "\r").split("\r") if part.startswith("training:")]
    assert bars and "1.28k/1.28k" in bars[-1] and "reward=" in bars[-1]  # this run's share, and the reward
    assert "| rollout/" in captured.out and "ep_rew_mean" in captured.out  # SB3's statistics on stdout
    rows = (out / "logs" / "progress.csv").read_text().splitlines()
    assert "train/value_loss" in rows[0] and "rollout/ep_rew_mean" in rows[0] and len(rows) >= 2
    assert any(p.name.startswith("events.out.tfevents") for p in (out / "logs").iterdir())  # TensorBoard
    done = captured.out.strip().splitlines()[-1]
    assert done.startswith("done:") and all(Path(p).exists() for p in done.split("wrote ")[1].split(", "))
    assert json.loads((out / "checkpoint.json").read_text())["observation_layout"][0] == ["obstacle", 9]

    from stable_baselines3 import PPO

    from cellular_ants_env.training.policy import PPOPolicy

    env = ca.parallel_env("paper_rect")
    obs, _ = env.reset(seed=0)
    model = PPO.load(out / "checkpoint.zip", device="cpu")
    policy = PPOPolicy(env, path=out / "checkpoint.zip")
    batch = np.stack([obs[a] for a in env.agents])
    assert np.array_equal(policy.act_batch(batch), model.predict(batch, deterministic=True)[0])
    loss_params = [p for p in model.policy.parameters()]
    assert all(np.isfinite(p.detach().numpy()).all() for p in loss_params)


@pytest.mark.parametrize("name", ["ppo", "maskable_ppo", "imitation", "imitation_gru", "mappo"])
def test_every_shipped_seed_loads_and_acts(name: str) -> None:
    from cellular_ants_env.evaluation.episode import policy_factory
    from cellular_ants_env.training.shipped import LEARNED, member_checkpoint, members

    env = ca.parallel_env("webots_rect")  # 70 x 70: the size-free fields the runs read
    obs, infos = env.reset(seed=0)
    first = None
    for seed, member in zip(LEARNED[name], members(name), strict=True):
        meta = json.loads(member_checkpoint(member).with_suffix(".json").read_text())
        assert (meta["algorithm"], meta["seed"]) == (name, seed)  # the file is what its name says
        assert "to_nest" not in dict(meta["observation_layout"])  # size-free fields only
        assert meta["config"].get("slot_swaps", True) is True  # as evaluated (imitation plays the default env)
        policy = policy_factory(member)(env, seed=0)
        actions = policy.act({a: obs[a] for a in env.agents})
        assert set(actions) == set(env.agents)
        assert all(env.action_space(a).contains(v) for a, v in actions.items())
        if name != "ppo":  # chooses among the moves the robot's mask allows
            assert all(infos[a]["action_mask"][v] for a, v in actions.items())
        first = first or actions
    assert policy_factory(name)(env, seed=0).act({a: obs[a] for a in env.agents}) == first  # the name: seed 0
    size = sum(member_checkpoint(m).stat().st_size for n in LEARNED for m in members(n))
    assert size < 8 * 2**20  # a few MB in all


def test_a_checkpoint_of_another_layout_is_refused(tmp_path: Path) -> None:
    import gymnasium
    from stable_baselines3 import PPO

    from cellular_ants_env.training.policy import PPOPolicy

    other = PPO("MlpPolicy", gymnasium.make("CartPole-v1"), n_steps=16, batch_size=16, device="cpu")
    other.save(tmp_path / "cartpole.zip")  # observations of shape (4,)
    env = ca.parallel_env("paper_rect")
    with pytest.raises(ValueError, match=r"network reads 4 values, but with no layout recorded .* hold 51; this env.s"):
        PPOPolicy(env, path=tmp_path / "cartpole.zip")


def test_a_missing_checkpoint_is_named(tmp_path: Path) -> None:
    from cellular_ants_env.training.policy import PPOPolicy

    with pytest.raises(ValueError, match="missing.zip' is not a file"):
        PPOPolicy(ca.parallel_env("paper_rect"), path=tmp_path / "missing.zip")


def test_environments_reset_on_their_own_like_parallel_envs() -> None:
    # one robot per env on a small map: random walks reach the nest at different times
    scenario = ca.Scenario.from_ascii("S..\n...\n..N", n_groups=1, max_steps=15)
    vec = CellularAntsVecEnv(scenario, n_envs=4, seed=0)
    envs = [ca.parallel_env(scenario) for _ in range(4)]
    obs_vec = vec.reset()
    obs_par = [e.reset(seed=0)[0]["robot_0"] for e in envs]
    rng = np.random.default_rng(5)
    ends = [0, 0, 0, 0]
    staggered = False  # some env ended while others went on
    for _ in range(120):
        for b in range(4):
            assert np.array_equal(obs_vec[b], obs_par[b])
        actions = rng.integers(0, 9, size=4)
        obs_vec, rewards, dones, infos = vec.step(actions)
        staggered |= bool(dones.any() and not dones.all())
        for b, env in enumerate(envs):
            obs, reward, term, trunc, _ = env.step({"robot_0": int(actions[b])})
            assert rewards[b] == pytest.approx(reward["robot_0"], abs=1e-5)
            assert dones[b] == (term["robot_0"] or trunc["robot_0"])
            if dones[b]:
                ends[b] += 1
                assert np.array_equal(infos[b]["terminal_observation"], obs["robot_0"])
                assert infos[b]["TimeLimit.truncated"] == trunc["robot_0"]
                obs_par[b] = env.reset(seed=0)[0]["robot_0"]
            else:
                obs_par[b] = obs["robot_0"]
    assert staggered and min(ends) >= 2


def test_training_validates_at_least_every_million_steps_unless_told() -> None:
    import sys

    sys.path.insert(0, str(Path(__file__).resolve().parents[2] / "baselines"))
    import train_ppo

    config = {"eval": {"every_steps": 4_000_000, "family": "mixed", "maps": 1}, "checkpoint_every_steps": 10}
    assert train_ppo.Progress(Path("."), config, 0, 10, []).eval_every == 1_000_000
    assert train_ppo.Progress(Path("."), config, 0, 10, [], eval_every=250_000).eval_every == 250_000
    config["eval"]["every_steps"] = 500_000
    assert train_ppo.Progress(Path("."), config, 0, 10, []).eval_every == 500_000
    assert train_ppo.logger_formats(quiet=True)[0] == "csv"


def test_what_vecmonitor_writes_into_infos_never_shows_in_another_slot_or_step() -> None:
    from stable_baselines3.common.vec_env import VecMonitor, VecNormalize

    small = ca.Scenario.from_ascii("S.S\n...\nN.N", n_groups=1, max_steps=6)
    raw = CellularAntsVecEnv(small, n_envs=3, seed=0)
    vec = VecNormalize(VecMonitor(raw))
    vec.reset()
    rng = np.random.default_rng(0)
    episodes = 0
    for _ in range(40):
        _, _, dones, infos = vec.step(rng.integers(0, 9, size=vec.num_envs))
        assert len({id(info) for info in infos}) == len(infos)  # no dict shared between slots
        for slot, (done, info) in enumerate(zip(dones, infos)):
            if done:
                assert {"episode", "terminal_observation", "TimeLimit.truncated"} <= set(info), slot
                episodes += 1
            else:
                assert info == {}, (slot, info)  # nothing left from an earlier step's writes
        for info in infos:
            info["mine"] = 1  # a caller writing into every info: the next step starts clean
    assert episodes >= 6
