"""``baselines/train_imitation.py``: behaviour cloning and DAgger on ``pibt``'s moves."""

from __future__ import annotations

import json
import sys
from pathlib import Path
from typing import Any

import numpy as np
import pytest

pytest.importorskip("sb3_contrib")

import cellular_ants_env as ca
from cellular_ants_env.layout import FIELD_SIZES

sys.path.insert(0, str(Path(__file__).resolve().parents[2] / "baselines"))
import train_imitation as imitation

FIELDS = [f for f in FIELD_SIZES if f[0] not in ("to_nest", "to_start", "left", "right")]


def test_learner_moves_by_hand() -> None:
    """One hidden unit: h = tanh(x0 - x1); logits = (h, -h, 0.5): argmax among allowed moves."""
    weights = [
        (np.array([[1.0, -1.0]], dtype=np.float32), np.zeros(1, dtype=np.float32)),
        (np.array([[1.0], [-1.0], [0.0]], dtype=np.float32), np.array([0.0, 0.0, 0.5], dtype=np.float32)),
    ]
    x = np.array([[2.0, 0.0], [0.0, 2.0], [2.0, 0.0]], dtype=np.float32)  # h = 0.964, -0.964, 0.964
    masks = np.array([[1, 1, 1], [1, 1, 1], [0, 1, 1]], dtype=bool)
    assert imitation.learner_moves(weights, x, masks).tolist() == [0, 1, 2]


def test_an_episode_records_the_experts_legal_moves_and_repeats() -> None:
    job: imitation.Job = ("traps/12", 3, None, 1.0)
    first = imitation.play(job, FIELDS)
    again = imitation.play(job, FIELDS)
    for key in ("x", "mask", "label"):
        assert np.array_equal(first[key], again[key])
    assert first["x"].shape[1] == sum(size for _, size in FIELDS)
    assert len(first["label"]) > 0
    assert first["mask"][np.arange(len(first["label"])), first["label"]].all()  # pibt never picks a forbidden move
    waiting = next(k for k, (name, _) in enumerate(FIELDS) if name == "waiting")
    offset = sum(size for _, size in FIELDS[:waiting])
    assert (first["x"][:, offset] == 0).all()  # robots waiting off the grid are not samples
    assert first["success"] == 1.0  # the expert alone brings every robot home here


def test_rounds_use_disjoint_training_maps_per_seed() -> None:
    config = {"families": ["rects", "rooms"], "maps": 3, "dagger": {"maps": 2}}
    seen = [{job[0] for job in imitation.round_jobs(config, seed, k, None, 1.0)} for seed in (0, 1) for k in range(3)]
    assert sum(len(s) for s in seen) == len(set().union(*seen)) == 2 * (3 + 2 + 2) * 2


def _config(tmp_path: Path) -> Path:
    config: dict[str, Any] = json.loads(Path(imitation.__file__).with_name("imitation_config.json").read_text())
    config.update(families=["rects", "traps"], maps=2, net_arch=[16])
    config["dagger"] = {"maps": 1, "betas": [0.5]}
    config["train"] = {"epochs": 1, "batch_size": 256, "learning_rate": 0.001}
    config["eval"] = {"families": ["rects"], "maps": 1}
    path = tmp_path / "config.json"
    path.write_text(json.dumps(config))
    return path


def test_a_short_run_writes_a_checkpoint_the_safe_loader_reads_and_that_acts_among_allowed_moves(
    tmp_path: Path,
) -> None:
    from cellular_ants_env.training.policy import PPOPolicy

    out = tmp_path / "run"
    assert imitation.main(["--config", str(_config(tmp_path)), "--out", str(out), "--workers", "1"]) == 0
    curve = [json.loads(line) for line in (out / "curve.jsonl").read_text().splitlines()]
    assert [e["round"] for e in curve] == [0, 1] and curve[1]["samples"] > curve[0]["samples"]
    meta = json.loads((out / "checkpoint.json").read_text())
    assert (meta["algorithm"], meta["expert"], meta["rounds"]) == ("imitation", "pibt", 2)
    env = ca.parallel_env("paper_rect")
    obs, infos = env.reset(seed=0)
    policy = PPOPolicy(env, path=out / "checkpoint.zip")
    assert policy._masked
    actions = policy.act({a: obs[a] for a in env.agents})
    assert all(infos[a]["action_mask"][v] for a, v in actions.items())
    for k in (0, 1):
        with np.load(out / f"data_round{k}.npz", allow_pickle=False) as data:
            assert data["x"].shape[0] == data["label"].shape[0] == data["mask"].shape[0]


@pytest.mark.parametrize(
    ("change", "message"),
    [
        ({"families": ["labyrinths"]}, "families: .*labyrinths.* allowed: "),
        ({"fields": ["smell"]}, r"fields: unknown observation field\(s\) \['smell'\]"),
        ({"expert": "planner"}, "expert: only 'pibt'"),
        ({"dagger": {"maps": 1, "betas": [2]}}, r"dagger.betas must be numbers in 0..1"),
    ],
)
def test_a_bad_config_is_refused_by_field(tmp_path: Path, change: dict[str, Any], message: str, capsys: Any) -> None:
    path = _config(tmp_path)
    config = json.loads(path.read_text())
    config.update(change)
    path.write_text(json.dumps(config))
    with pytest.raises(SystemExit):
        imitation.main(["--config", str(path), "--out", str(tmp_path / "x")])
    import re

    assert re.search(message, capsys.readouterr().err)
    assert not (tmp_path / "x").exists()  # refused before anything is written
