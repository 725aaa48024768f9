"""Files a user receives from someone else (episode logs, checkpoints) never run code when loaded."""

from __future__ import annotations

import json
import sys
from pathlib import Path

import pytest

from cellular_ants_env.cli import main

EVIL = """
from pathlib import Path
Path({marker!r}).write_text("ran")
def make(env, seed=None):
    raise SystemExit("ran")
"""


def test_a_logged_policy_that_names_a_module_is_refused_and_never_imported(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    marker = tmp_path / "marker"
    (tmp_path / "evilpol.py").write_text(EVIL.format(marker=str(marker)))
    monkeypatch.chdir(tmp_path)
    monkeypatch.syspath_prepend(str(tmp_path))
    log = tmp_path / "episodes.jsonl"
    log.write_text(json.dumps({"scenario": "paper_rect", "policy": "evilpol:make", "seed": 0}) + "\n")
    with pytest.raises(SystemExit) as exit_info:
        main(["render", "--episode", str(log), "--out", str(tmp_path / "x.gif")])
    err = capsys.readouterr().err
    assert exit_info.value.code == 2 and "'evilpol:make', which is not a built-in policy" in err
    assert not marker.exists() and "evilpol" not in sys.modules


def test_a_logged_builtin_policy_renders_and_an_explicit_policy_wins(tmp_path: Path) -> None:
    log = tmp_path / "episodes.jsonl"
    log.write_text(json.dumps({"scenario": "paper_rect", "policy": "greedy", "seed": 1, "backend": "grid"}) + "\n")
    assert main(["render", "--episode", str(log), "--out", str(tmp_path / "a.gif")]) == 0
    assert (tmp_path / "a.gif").stat().st_size > 0
    assert main(["render", "--episode", str(log), "--policy", "random", "--out", str(tmp_path / "b.gif")]) == 0


@pytest.mark.parametrize(
    ("line", "message"),
    [
        ("[1, 2]", "needs scenario"),
        ('{"scenario": "paper_rect", "policy": "greedy", "seed": "zero"}', "needs scenario"),
        ("{not json", "is not JSON"),
        ('{"scenario": "paper_rect", "policy": "greedy", "seed": 0, "backend": "gpu"}', "names backend 'gpu'"),
    ],
)
def test_a_bad_logged_record_is_one_clear_error(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], line: str, message: str
) -> None:
    log = tmp_path / "episodes.jsonl"
    log.write_text(line + "\n")
    with pytest.raises(SystemExit) as exit_info:
        main(["render", "--episode", str(log), "--out", str(tmp_path / "x.gif")])
    assert exit_info.value.code == 2 and message in capsys.readouterr().err


# ---------------------------------------------------------------------------- checkpoints
def crafted(tmp_path: Path, marker: Path, *, into: str) -> Path:
    """The shipped checkpoint with a pickle that writes ``marker`` when unpickled, put into the
    ``data`` entry (as a serialised policy class) or as the whole ``policy.pth``."""
    import base64
    import pickle
    import zipfile

    from cellular_ants_env.training.policy import SHIPPED

    class Payload:
        def __reduce__(self) -> tuple[object, tuple[str]]:
            return (exec, (f"open({str(marker)!r}, 'w').write('ran')",))

    bad = pickle.dumps(Payload())
    out = tmp_path / "crafted.zip"
    with zipfile.ZipFile(SHIPPED) as src, zipfile.ZipFile(out, "w") as dst:
        for name in src.namelist():
            content = src.read(name)
            if name == "data" and into == "data":
                data = json.loads(content)
                data["policy_class"][":serialized:"] = base64.b64encode(bad).decode()
                content = json.dumps(data).encode()
            elif name == "policy.pth" and into == "weights":
                content = bad
            dst.writestr(name, content)
    out.with_suffix(".json").write_bytes(SHIPPED.with_suffix(".json").read_bytes())  # its fields, as shipped
    return out


def test_a_checkpoint_with_a_crafted_pickle_in_its_data_loads_without_running_it(tmp_path: Path) -> None:
    pytest.importorskip("torch")
    import numpy as np

    import cellular_ants_env as ca
    from cellular_ants_env.training.policy import PPOPolicy

    marker = tmp_path / "marker"
    env = ca.parallel_env("paper_rect")
    policy = PPOPolicy(env, path=crafted(tmp_path, marker, into="data"))  # the weights are the shipped ones
    obs, _ = env.reset(seed=0)
    assert policy.act_batch(np.stack([obs[a] for a in env.agents])).shape == (10,)
    assert not marker.exists()


def test_sb3s_own_loader_would_run_that_pickle(tmp_path: Path) -> None:
    """What the safe loader protects from: SB3's loader unpickles ``data`` (hence ``--resume``
    of one's own runs only)."""
    pytest.importorskip("stable_baselines3")
    from stable_baselines3 import PPO

    marker = tmp_path / "marker"
    path = crafted(tmp_path, marker, into="data")
    try:
        PPO.load(path, device="cpu")
    except Exception:
        pass  # the payload is no policy class; what matters is that it ran
    assert marker.exists()


def test_pickled_objects_in_the_weights_are_refused_without_running(tmp_path: Path) -> None:
    pytest.importorskip("torch")
    import cellular_ants_env as ca
    from cellular_ants_env.training.checkpoint import CheckpointError
    from cellular_ants_env.training.policy import PPOPolicy

    marker = tmp_path / "marker"
    with pytest.raises(CheckpointError, match="'policy.pth' holds more than weights"):
        PPOPolicy(ca.parallel_env("paper_rect"), path=crafted(tmp_path, marker, into="weights"))
    assert not marker.exists()


@pytest.mark.parametrize(
    ("content", "message"),
    [(b"not a zip", "is not a zip file"), (None, "has no 'policy.pth' and 'data' entries")],
)
def test_files_that_are_no_checkpoint_are_named(tmp_path: Path, content: bytes | None, message: str) -> None:
    pytest.importorskip("torch")
    import zipfile

    from cellular_ants_env.training.checkpoint import CheckpointError, read_checkpoint

    path = tmp_path / "x.zip"
    if content is None:
        with zipfile.ZipFile(path, "w") as z:
            z.writestr("readme.txt", "hello")
    else:
        path.write_bytes(content)
    with pytest.raises(CheckpointError, match=message) as err:
        read_checkpoint(path)
    assert str(path) in str(err.value)


def test_evaluate_and_leaderboard_take_a_checkpoint(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    pytest.importorskip("torch")
    from cellular_ants_env.training.policy import SHIPPED

    log = tmp_path / "log.jsonl"
    args = ["evaluate", "--checkpoint", str(SHIPPED), "--scenario", "paper_rect", "--episodes", "2"]
    assert main([*args, "--out", str(log), "--no-progress"]) == 0
    records = [json.loads(line) for line in log.read_text().splitlines()]
    assert len(records) == 2 and all(r["checkpoint"] and r["policy"].startswith("checkpoint:") for r in records)
    assert all(r["metrics"]["success"] for r in records)  # the shipped PPO solves paper_rect
    # a checkpoint that does not fit is refused before the leaderboard writes anything
    (tmp_path / "bad.zip").write_bytes(b"junk")
    with pytest.raises(SystemExit):
        main(["leaderboard", "--checkpoint", str(tmp_path / "bad.zip"), "--quick", "--out", str(tmp_path / "lb")])
    assert "is not a zip file" in capsys.readouterr().err and not (tmp_path / "lb" / "episodes.jsonl").exists()
