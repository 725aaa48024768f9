"""The recurrent actor: its numpy step against the torch module it is trained as, by hand, its
pickle-free checkpoint, the policy's memories, and ``train_imitation.py``'s recurrent runs."""

from __future__ import annotations

import importlib.util
import io
import json
import math
import pickle
import sys
import zipfile
from pathlib import Path
from typing import Any

import numpy as np
import pytest

pytest.importorskip("torch")
pytest.importorskip("sb3_contrib")

import torch

import cellular_ants_env as ca
from cellular_ants_env.layout import FIELD_SIZES
from cellular_ants_env.training.checkpoint import read_policy
from cellular_ants_env.training.network import CheckpointError
from cellular_ants_env.training.policy import PPOPolicy, RecurrentPolicy, load_policy
from cellular_ants_env.training.recurrent import (
    ALGORITHM,
    ENTRIES,
    RecurrentNetwork,
    expected_shapes,
    read_recurrent,
    write_recurrent,
)

sys.path.insert(0, str(Path(__file__).resolve().parents[2] / "baselines"))
import train_imitation as imitation

FIELDS = tuple(f for f in FIELD_SIZES if f[0] not in ("to_nest", "to_start", "left", "right"))
INPUTS = sum(k for _, k in FIELDS)


def _actor(hidden: int, seed: int) -> Any:
    torch.manual_seed(seed)
    return imitation.gru_actor(INPUTS, hidden)


def _save(tmp_path: Path, arrays: dict[str, Any], meta: dict[str, Any] | None = None) -> Path:
    path = tmp_path / "gru.zip"
    write_recurrent(path, arrays)
    record = {"algorithm": ALGORITHM, "observation_layout": [list(f) for f in FIELDS]} if meta is None else meta
    path.with_suffix(".json").write_text(json.dumps(record))
    return path


@pytest.mark.parametrize(("hidden", "batch", "steps", "seed"), [(1, 1, 1, 0), (7, 5, 40, 1), (64, 13, 9, 2)])
def test_the_numpy_step_is_the_torch_module_over_a_sequence(hidden: int, batch: int, steps: int, seed: int) -> None:
    module = _actor(hidden, seed)
    with torch.no_grad():  # weights far from the initial scale, to reach the gates' tails
        for p in module.parameters():
            p.mul_(3.0)
    x = np.random.default_rng(seed).normal(0.0, 2.0, size=(batch, steps, INPUTS)).astype(np.float32)
    with torch.no_grad():
        expected = module(torch.as_tensor(x)).numpy()
    network = RecurrentNetwork("t", module.arrays(), FIELDS)
    h = network.initial(batch)
    for t in range(steps):
        logits, h = network.step(x[:, t], h)
        np.testing.assert_allclose(logits, expected[:, t], rtol=1e-4, atol=2e-5)


def test_one_gru_step_by_hand() -> None:
    """One unit, a zero encoding: r = sigmoid(0) = 1/2, z = sigmoid(ln 3) = 3/4,
    n = tanh(1/2 * 1) = 0.46211716, h' = (1 - z) n + z h = 0.11552929 + 0.75 * 0.2 = 0.26552929;
    logits = (e, h') @ W_a.T + b_a = (2 h', -h' + 1)."""
    shapes = expected_shapes(inputs=2, embed=1, hidden=1, actions=2)
    arrays = {k: np.zeros(s, dtype=np.float32) for k, s in shapes.items()}
    arrays["gru_bias_ih"][:] = [0.0, math.log(3.0), 0.0]
    arrays["gru_bias_hh"][:] = [0.0, 0.0, 1.0]
    arrays["action_weight"][:] = [[5.0, 2.0], [7.0, -1.0]]  # the encoding is 0: its column adds nothing
    arrays["action_bias"][:] = [0.0, 1.0]
    network = RecurrentNetwork("hand", arrays, (("x", 2),))
    logits, h = network.step(np.array([[3.0, -4.0]], dtype=np.float32), np.array([[0.2]], dtype=np.float32))
    assert h[0, 0] == pytest.approx(0.26552929, abs=1e-7)
    assert logits[0].tolist() == pytest.approx([2 * 0.26552929, 1 - 0.26552929], abs=1e-6)


def test_a_checkpoint_reads_back_to_the_same_arrays_and_policy(tmp_path: Path) -> None:
    arrays = _actor(8, 0).arrays()
    path = _save(tmp_path, arrays)
    network = read_policy(path)
    assert isinstance(network, RecurrentNetwork) and network.layout == FIELDS
    assert all(np.array_equal(network.arrays[k], arrays[k]) for k in ENTRIES)
    env = ca.parallel_env("paper_rect")
    assert isinstance(load_policy(env, path), RecurrentPolicy)
    with pytest.raises(ValueError, match="holds a recurrent actor"):
        PPOPolicy(env, path=path)


def _with_entry(tmp_path: Path, arrays: dict[str, Any], name: str, value: Any) -> Path:
    path = _save(tmp_path, arrays)
    with zipfile.ZipFile(path, "a") as archive:
        buffer = io.BytesIO()
        np.save(buffer, value, allow_pickle=True)
        archive.writestr(f"{name}.npy", buffer.getvalue())
    return path


class Payload:
    def __reduce__(self) -> Any:
        return (Path.touch, (Path(MARKER[0]),))


MARKER: list[str] = [""]


def test_a_pickled_array_is_refused_without_running(tmp_path: Path) -> None:
    arrays = _actor(4, 0).arrays()
    MARKER[0] = str(tmp_path / "ran")
    path = tmp_path / "gru.zip"
    entries = {k: v for k, v in arrays.items() if k != "action_bias"}
    payload = np.array([Payload()], dtype=object)
    buffer = io.BytesIO()
    np.savez(buffer, **entries, action_bias=payload)
    path.write_bytes(buffer.getvalue())
    path.with_suffix(".json").write_text(json.dumps({"algorithm": ALGORITHM, "observation_layout": [["x", 1]]}))
    assert pickle.dumps(payload)  # the entry really holds a pickle
    with pytest.raises(CheckpointError, match="cannot be read without pickle"):
        read_recurrent(path)
    assert not (tmp_path / "ran").exists()


@pytest.mark.parametrize(
    ("damage", "message"),
    [
        ("extra", "holds exactly"),
        ("nan", "'gru_weight_hh' holds NaN"),
        ("int", "'encoder_bias' is int64"),
        ("shape", r"do not fit each other: gru_weight_hh \(12, 5\) \(expected \(12, 4\)\)$"),
        ("no_json", "is missing: a recurrent checkpoint needs its observation layout"),
        ("algorithm", "algorithm must be 'imitation_gru'"),
        ("layout", "observation_layout must be"),
    ],
)
def test_a_damaged_checkpoint_is_named(tmp_path: Path, damage: str, message: str) -> None:
    arrays = _actor(4, 0).arrays()
    meta: dict[str, Any] = {"algorithm": ALGORITHM, "observation_layout": [list(f) for f in FIELDS]}
    if damage == "extra":
        path = _with_entry(tmp_path, arrays, "critic", np.zeros(3))
    else:
        if damage == "nan":
            arrays["gru_weight_hh"][0, 0] = np.nan
        if damage == "shape":
            arrays["gru_weight_hh"] = np.zeros((12, 5), dtype=np.float32)
        if damage == "algorithm":
            meta["algorithm"] = "imitation"
        if damage == "layout":
            meta["observation_layout"] = [["obstacle", "nine"]]
        path = _save(tmp_path, arrays, meta)
        if damage == "int":
            buffer = io.BytesIO()
            np.savez(buffer, **{**arrays, "encoder_bias": np.zeros(4, dtype=np.int64)})
            path.write_bytes(buffer.getvalue())
        if damage == "no_json":
            path.with_suffix(".json").unlink()
    with pytest.raises(CheckpointError, match=message):
        read_policy(path)


def test_the_policy_acts_as_the_module_reads_each_robots_sequence(tmp_path: Path) -> None:
    """An episode acted by the policy: each robot's moves from its release are the torch
    module's masked arg-max over that robot's observations so far (memories carried, zero at
    release), and the episode repeats after ``reset``."""
    module = _actor(16, 3)
    env = ca.parallel_env("traps/12", on_arrival="leave")
    policy = RecurrentPolicy(env, network=RecurrentNetwork("t", module.arrays(), FIELDS))
    columns = env.layout.columns(FIELDS)
    waiting = env.layout.slices["waiting"]

    released: dict[str, int] = {}
    memories: dict[str, list[Any]] = {}

    def episode() -> tuple[dict[str, list[Any]], dict[str, list[Any]], dict[str, list[int]]]:
        seen: dict[str, list[Any]] = {}
        masks: dict[str, list[Any]] = {}
        moves: dict[str, list[int]] = {}
        obs, infos = env.reset(seed=0)
        policy.reset()
        for t in range(400):
            if not env.agents:
                break
            actions = policy.act({a: obs[a] for a in env.agents})
            for a in env.agents:
                assert infos[a]["action_mask"][actions[a]]  # among the allowed moves
                if obs[a][waiting][0] == 0:
                    released.setdefault(a, t)
                    seen.setdefault(a, []).append(obs[a][columns])
                    masks.setdefault(a, []).append(infos[a]["action_mask"].astype(bool))
                    memories.setdefault(a, []).append(policy._memory[a].copy())
                    moves.setdefault(a, []).append(actions[a])
            obs, _, _, _, infos = env.step(actions)
        return seen, masks, moves

    seen, masks, moves = episode()
    assert len(seen) >= 2 and max(len(v) for v in seen.values()) > 20
    assert sum(t > 10 for t in released.values()) >= 3  # robots released late: their memories start then
    for a, xs in seen.items():
        x = torch.as_tensor(np.stack(xs)[None])
        with torch.no_grad():
            logits = module(x)[0].numpy()
            states, _ = module.gru(torch.tanh(module.encoder(x)))
        expected = np.argmax(np.where(np.stack(masks[a]), logits, -np.inf), axis=1)
        assert expected.tolist() == moves[a], a
        np.testing.assert_allclose(np.stack(memories[a]), states[0].numpy(), atol=1e-5)  # from zero at release
    assert episode()[2] == moves  # reset forgets every memory: the same episode again
    with pytest.raises(TypeError, match="acts through act"):
        policy.act_batch(np.zeros((1, env.layout.size), dtype=np.float32))


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_sequence_batches_cover_every_sample_once_in_step_order(seed: int) -> None:
    rng = np.random.default_rng(seed)
    lengths = rng.integers(1, 60, size=200)
    seq = np.repeat(np.arange(200) * 7 + 3, lengths)  # ids need not be contiguous numbers
    batches = imitation.sequence_batches(seq, budget=256)
    rows = np.concatenate(batches)
    covered = np.concatenate([np.arange(s, s + n) for s, n in rows])
    assert np.array_equal(np.sort(covered), np.arange(len(seq)))
    assert sorted(rows[:, 1].tolist()) == sorted(lengths.tolist())
    for b in batches:
        assert len(b) == 1 or len(b) * b[:, 1].max() <= 256
        assert all(len(set(seq[s : s + n])) == 1 for s, n in b)


def test_a_recurrent_episode_is_recorded_robot_by_robot() -> None:
    module = _actor(8, 0)
    job: imitation.Job = ("traps/12", 3, module.arrays(), 0.0)  # the learner alone
    first = imitation.play(job, list(FIELDS))
    again = imitation.play(job, list(FIELDS))
    assert all(np.array_equal(first[k], again[k]) for k in ("x", "mask", "label", "seq"))
    assert (np.diff(first["seq"]) >= 0).all() and len(np.unique(first["seq"])) > 1  # one run per robot
    waiting = sum(k for name, k in FIELDS[: [n for n, _ in FIELDS].index("waiting")])
    assert (first["x"][:, waiting] == 0).all()  # from its release on


def _config(tmp_path: Path, **change: Any) -> Path:
    config: dict[str, Any] = json.loads(Path(imitation.__file__).with_name("imitation_gru_config.json").read_text())
    config.update(families=["rects", "traps"], maps=2, recurrent={"hidden": 8})
    config["dagger"] = {"maps": 1, "betas": [0.5]}
    config["train"] = {"epochs": 1, "batch_size": 512, "learning_rate": 0.001}
    config["eval"] = {"families": ["rects"], "maps": 1}
    config.update(change)
    path = tmp_path / "config.json"
    path.write_text(json.dumps(config))
    return path


def test_a_short_recurrent_run_writes_checkpoints_the_registry_loader_reads(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "run"
    assert imitation.main(["--config", str(_config(tmp_path)), "--out", str(out), "--workers", "1"]) == 0
    wrote = capsys.readouterr().out.rsplit("; wrote ", 1)[1].strip().split(", ")
    assert len(wrote) >= 5 and all(Path(p).is_file() for p in wrote)  # every path it names exists
    drawn = importlib.util.find_spec("matplotlib") is not None
    assert (str(out / "curve.png") in wrote) == drawn  # the curve is drawn where matplotlib is installed
    meta = json.loads((out / "checkpoint.json").read_text())
    assert (meta["algorithm"], meta["rounds"]) == ("imitation_gru", 2)
    for name in ("checkpoint.zip", "best.zip"):
        network = read_policy(out / name)
        assert isinstance(network, RecurrentNetwork) and network.hidden == 8
    with np.load(out / "data_round1.npz", allow_pickle=False) as data:
        assert data["seq"].shape == data["label"].shape
    env = ca.parallel_env("paper_rect")
    obs, infos = env.reset(seed=0)
    actions = load_policy(env, out / "best.zip").act({a: obs[a] for a in env.agents})
    assert all(infos[a]["action_mask"][v] for a, v in actions.items())


@pytest.mark.parametrize("recurrent", [{"hidden": 0}, {"hidden": 8.5}, {"hidden": 8, "layers": 2}, [8]])
def test_a_bad_recurrent_config_is_refused(tmp_path: Path, recurrent: Any, capsys: Any) -> None:
    path = _config(tmp_path, recurrent=recurrent)
    with pytest.raises(SystemExit):
        imitation.main(["--config", str(path), "--out", str(tmp_path / "x")])
    assert "recurrent must be" in capsys.readouterr().err
    assert not (tmp_path / "x").exists()


def test_evaluate_takes_a_recurrent_checkpoint_and_the_name_acts_as_seed_0(tmp_path: Path) -> None:
    from cellular_ants_env.cli import main
    from cellular_ants_env.evaluation.episode import policy_factory
    from cellular_ants_env.training.shipped import shipped_checkpoint

    shipped = shipped_checkpoint("imitation_gru", 0)
    log = tmp_path / "log.jsonl"
    args = ["evaluate", "--checkpoint", str(shipped), "--scenario", "paper_rect", "--episodes", "2"]
    assert main([*args, "--out", str(log), "--no-progress"]) == 0
    records = [json.loads(line) for line in log.read_text().splitlines()]
    assert len(records) == 2 and all(r["policy"].startswith("checkpoint:") and r["checkpoint"] for r in records)
    by_name = tmp_path / "named.jsonl"
    named = ["evaluate", "--policy", "imitation_gru", "--scenario", "paper_rect", "--episodes", "2"]
    assert main([*named, "--out", str(by_name), "--no-progress"]) == 0
    again = [json.loads(line) for line in by_name.read_text().splitlines()]
    assert [r["metrics"] for r in again] == [r["metrics"] for r in records]  # the same network, the same episodes
    assert isinstance(policy_factory("imitation_gru/seed2")(ca.parallel_env("paper_rect")), RecurrentPolicy)


def test_predict_with_memories_passed_in_acts_as_act() -> None:
    module = _actor(16, 4)
    env = ca.parallel_env("traps/12", on_arrival="stay")  # every robot stays: one row per robot throughout
    network = RecurrentNetwork("t", module.arrays(), FIELDS)
    named, explicit = RecurrentPolicy(env, network=network), RecurrentPolicy(env, network=network)
    obs, _ = env.reset(seed=0)
    state = None
    for t in range(80):
        batch = np.stack([obs[a] for a in env.agents])
        moves, state = explicit.predict(batch, state, episode_start=np.full(len(batch), t == 0))
        by_name = named.act({a: obs[a] for a in env.agents})
        assert moves.tolist() == [by_name[a] for a in env.agents]
        obs, *_ = env.step(dict(zip(env.agents, moves.tolist(), strict=True)))
    assert np.abs(state).max() > 0
    one, memory = explicit.predict(batch[0])
    assert np.ndim(one) == 0 and memory.shape == (1, 16)
    restarted, _ = explicit.predict(batch, state, episode_start=np.ones(len(batch), dtype=bool))
    assert restarted.tolist() == explicit.predict(batch)[0].tolist()  # episode_start: memories from zero
    with pytest.raises(ValueError, match=r"state must have shape \(10, 16\)"):
        explicit.predict(batch, np.zeros((3, 16)))
