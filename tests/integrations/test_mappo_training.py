"""``baselines/train_mappo.py``: MAPPO with TorchRL on the batched env, its actor saved as a
checkpoint the safe loader reads (skipped where torchrl or sb3-contrib is not installed)."""

from __future__ import annotations

import json
import sys
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("torchrl")
pytest.importorskip("sb3_contrib")

import cellular_ants_env as ca
from cellular_ants_env.training.checkpoint import read_policy

sys.path.insert(0, str(Path(__file__).resolve().parents[2] / "baselines"))


def small_config() -> dict:
    return {
        "scenario": ["rooms", "bays"],
        "n_envs": 3,
        "fields": ["obstacle", "robot", "nest", "heading", "waiting", "arrived", "nest_dir", "nest_near"],
        "slot_swaps": True,
        "mappo": {
            "learning_rate": 0.001,
            "steps_per_batch": 16,
            "minibatch_rows": 160,
            "epochs": 2,
            "gamma": 0.97,
            "gae_lambda": 0.95,
            "clip_range": 0.2,
            "ent_coef": 0.01,
            "max_grad_norm": 0.5,
            "net_arch": [16, 16],
            "critic_state_width": 8,
            "critic_arch": [8],
        },
        "eval": {"every_steps": 960, "families": ["bays"], "maps": 1},
    }


def test_mappo_trains_saves_and_its_actor_plays_masked_moves(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    import train_mappo

    path = tmp_path / "config.json"
    path.write_text(json.dumps(small_config()))
    out = tmp_path / "run"
    assert train_mappo.main(["--config", str(path), "--total-steps", "1900", "--out", str(out)]) == 0
    meta = json.loads((out / "checkpoint.json").read_text())
    assert meta["algorithm"] == "mappo" and meta["steps"] == 1920 and meta["seed"] == 0  # 4 batches of 3 x 16 x 10
    assert meta["observation_layout"][0] == ["obstacle", 9] and "cellular_ants_env" in meta["versions"]
    rows = (out / "logs" / "progress.csv").read_text().splitlines()
    assert rows[0].startswith("steps,seconds,reward,loss_objective,loss_critic") and len(rows) == 5
    curve = [json.loads(line) for line in (out / "curve.jsonl").read_text().splitlines()]
    assert [c["steps"] for c in curve] == [960, 1920] and (out / "best.zip").exists()
    done = capsys.readouterr().out.strip().splitlines()[-1]
    assert done.startswith("done:") and all(Path(p).exists() for p in done.split("wrote ")[1].split(", "))
    with pytest.raises(SystemExit):  # a folder that holds a run is not overwritten
        train_mappo.main(["--config", str(path), "--total-steps", "10", "--out", str(out)])

    network = read_policy(out / "checkpoint.zip")  # the safe loader: no code from the file runs
    assert network.masked
    from cellular_ants_env.training.policy import load_policy

    env = ca.parallel_env("paper_dynamic")
    policy = load_policy(env, out / "checkpoint.zip")
    obs, infos = env.reset(seed=0)
    forbidden = 0
    for _ in range(40):
        actions = policy.act(obs)
        forbidden += sum(int(infos[a]["action_mask"][act] == 0) for a, act in actions.items())
        obs, _, _, _, infos = env.step(actions)
    assert forbidden == 0  # the actor chooses among the moves its masks allow


def test_the_actor_and_the_saved_model_agree() -> None:
    """The TorchRL actor is the SB3 model's actor layers: the same logits, the same weights saved."""
    import torch
    import train_mappo

    config = small_config()
    fields = train_mappo.observation_fields(config)
    model = train_mappo.sb3_model(config, fields, seed=1)
    env = ca.parallel_env("rooms/3")
    columns = torch.as_tensor(env.layout.columns([(n, k) for n, k in fields]))
    actor = train_mappo.Actor(model.policy.mlp_extractor.policy_net, model.policy.action_net, columns)
    obs, _ = env.reset(seed=0)
    batch = torch.as_tensor(np.stack([obs[a] for a in env.agents]))
    features = batch[:, columns]
    expected = model.policy.action_net(model.policy.mlp_extractor.forward_actor(features))
    assert torch.equal(actor(batch), expected)
    with pytest.raises(ValueError, match="unknown observation field"):
        train_mappo.observation_fields({"fields": ["obstacle", "goal"]})
