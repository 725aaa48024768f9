"""baselines/train_rllib.py: one iteration, a checkpoint evaluated through the CLI, read safely."""

from __future__ import annotations

import json
import pickle
import sys
from pathlib import Path
from typing import Any

import numpy as np
import pytest

pytest.importorskip("ray")
pytest.importorskip("msgpack_numpy")

from cellular_ants_env.training.checkpoint import CheckpointError
from cellular_ants_env.training.rllib_checkpoint import read_rllib_checkpoint

BASELINES = Path(__file__).resolve().parents[2] / "baselines"
MODULE = Path("learner_group") / "learner" / "rl_module" / "shared"


@pytest.fixture(scope="module")
def checkpoint(tmp_path_factory: pytest.TempPathFactory) -> Path:
    sys.path.insert(0, str(BASELINES))
    import train_rllib

    out = tmp_path_factory.mktemp("rllib") / "ckpt"
    args = ["--iterations", "1", "--batch", "200", "--epochs", "1", "--val-maps", "1", "--out", str(out)]
    assert train_rllib.main(args) == 0
    return out


class Marker:
    """Unpickling this writes a file: a test sees whether a loader ran code from a checkpoint."""

    path = ""

    def __reduce__(self) -> Any:
        return (Path(self.path).write_text, ("ran",))


@pytest.mark.slow
def test_the_loader_acts_as_rllib_s_own_module(checkpoint: Path) -> None:
    import torch
    from ray.rllib.core.rl_module.rl_module import RLModule

    import cellular_ants_env as ca

    env = ca.parallel_env("mixed/2000000")
    obs, _ = env.reset(seed=0)
    batch = np.stack(list(obs.values()))
    ours = read_rllib_checkpoint(checkpoint)
    ours.check_fits(env.layout)
    with torch.no_grad():
        logits = ours.module()(torch.as_tensor(batch)).numpy()
        reference = RLModule.from_checkpoint(checkpoint / MODULE)  # RLlib's loader (unpickles): our own file
        theirs = reference.forward_inference({"obs": torch.as_tensor(batch)})["action_dist_inputs"].numpy()
    np.testing.assert_allclose(logits, theirs, rtol=1e-5, atol=1e-6)


@pytest.mark.slow
def test_the_checkpoint_is_evaluated_through_the_cli(checkpoint: Path, tmp_path: Path) -> None:
    from cellular_ants_env.cli import main as cli

    log = tmp_path / "eval.jsonl"
    args = ["evaluate", "--checkpoint", str(checkpoint), "--scenario", "paper_rect", "--episodes", "2"]
    assert cli([*args, "--out", str(log), "--no-progress"]) == 0
    records = [json.loads(line) for line in log.read_text().splitlines()]
    assert len(records) == 2 and records[0]["policy"] == f"checkpoint:{checkpoint}"
    assert len(records[0]["checkpoint"]) == 64
    assert (checkpoint.parent / "ckpt_curve.jsonl").is_file()  # the validation line of the iteration


@pytest.mark.slow
def test_nothing_pickled_is_opened_and_bad_weights_are_refused(checkpoint: Path, tmp_path: Path) -> None:
    import shutil

    import msgpack

    copy = tmp_path / "copy"
    shutil.copytree(checkpoint, copy)
    Marker.path = str(tmp_path / "ran")
    for pkl in copy.rglob("*.pkl"):
        pkl.write_bytes(pickle.dumps(Marker()))
    read_rllib_checkpoint(copy)
    assert not (tmp_path / "ran").exists()

    state_file = copy / MODULE / "module_state.msgpack"
    state = msgpack.unpackb(state_file.read_bytes(), raw=False, strict_map_key=False)
    name = next(k for k in state if k.endswith("mlp.0.weight"))
    state[name] = {b"nd": True, b"type": "|O", b"kind": b"", b"shape": [1], b"data": pickle.dumps(Marker())}
    state_file.write_bytes(msgpack.packb(state))
    with pytest.raises(CheckpointError, match=r"has dtype '\|O'; allowed: <f4"):
        read_rllib_checkpoint(copy)
    assert not (tmp_path / "ran").exists()
    (copy / "cellular_ants.json").unlink()
    with pytest.raises(CheckpointError, match="has no cellular_ants.json"):
        read_rllib_checkpoint(copy)


@pytest.mark.slow
def test_the_run_logs_every_iteration_and_plots_its_curve(checkpoint: Path) -> None:
    import csv
    import importlib.util

    logs = checkpoint.with_name(checkpoint.name + "_logs")
    with open(logs / "progress.csv", newline="") as handle:
        rows = list(csv.DictReader(handle))
    assert [r["iteration"] for r in rows] == ["1"] and int(rows[0]["agent_steps"]) > 0
    assert rows[0]["success"] != ""  # the validation of the last iteration is in the row
    curve = checkpoint.with_name(checkpoint.name + "_curve.jsonl")
    assert json.loads(curve.read_text().splitlines()[0])["steps"] == int(rows[0]["agent_steps"])
    if importlib.util.find_spec("tensorboard") is not None:
        assert any(p.name.startswith("events.out.tfevents") for p in logs.iterdir())
    if importlib.util.find_spec("matplotlib") is not None:
        assert curve.with_suffix(".png").stat().st_size > 0
