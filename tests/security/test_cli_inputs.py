"""Command-line inputs that used to hang, run work before failing, or escape as tracebacks:
each is one line and exit status 2 before any episode runs or any file is written."""

from __future__ import annotations

from pathlib import Path

import pytest

import cellular_ants_env as ca
from cellular_ants_env.cli import main
from cellular_ants_env.planners import PlannerPolicy
from cellular_ants_env.rollout import rollout


def refused(argv: list[str], capsys: pytest.CaptureFixture[str]) -> str:
    with pytest.raises(SystemExit) as exit_info:
        main(argv)
    assert exit_info.value.code == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) <= 2  # the usage line and the error
    return err[-1]


def test_a_device_as_checkpoint_is_refused_before_it_is_read(capsys: pytest.CaptureFixture[str]) -> None:
    pytest.importorskip("torch")
    # /dev/zero used to be hashed first: read for ever
    assert "checkpoint '/dev/zero' is not a file" in refused(["evaluate", "--checkpoint", "/dev/zero"], capsys)


def test_a_callable_that_is_no_policy_factory_is_refused(capsys: pytest.CaptureFixture[str]) -> None:
    message = refused(["evaluate", "--policy", "os:system", "--scenario", "paper_rect", "--episodes", "1"], capsys)
    assert "policy 'os:system' must be a factory called as factory(env, seed=...)" in message


def test_a_bad_scenario_is_refused_before_the_log_is_opened(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    log = tmp_path / "out" / "episodes.jsonl"
    message = refused(["evaluate", "--policy", "greedy", "--scenario", "nope", "--out", str(log)], capsys)
    assert "unknown scenario 'nope'" in message and not log.exists() and not log.parent.exists()


@pytest.mark.parametrize("flag", [["--seed", "4"], ["--episodes", "3"], ["--backend", "physics"]])
def test_scenario_options_without_a_scenario_are_refused_not_ignored(
    flag: list[str], capsys: pytest.CaptureFixture[str]
) -> None:
    message = refused(["evaluate", "--policy", "greedy", "--suite", "paper", "--quick", *flag], capsys)
    assert f"{flag[0]}: only with --scenario" in message


def test_path_efficiency_is_at_most_one_by_construction() -> None:
    env = ca.parallel_env(ca.Scenario.from_ascii("S..\n...\n..N", n_groups=1))
    assert rollout(env, PlannerPolicy(env), 0).metrics["path_efficiency"] == pytest.approx(1.0)
    env.simulation.scoring.path_length[...] *= 0.9  # a body stops short of its nest cell's centre
    assert env.episode_metrics()["path_efficiency"] == 1.0


def test_an_mp4_without_its_writer_is_refused_before_the_episode_is_played(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    import importlib.util

    import cellular_ants_env.cli as cli

    real = importlib.util.find_spec
    monkeypatch.setattr(
        importlib.util, "find_spec", lambda name, *a: None if name.startswith("imageio") else real(name, *a)
    )
    played: list[str] = []
    monkeypatch.setattr(cli, "record_frames", lambda *a, **k: played.append("episode") or ([], None))
    message = refused(["render", "--out", str(tmp_path / "x.mp4")], capsys)
    assert "MP4 export needs imageio" in message and played == [] and not (tmp_path / "x.mp4").exists()


def test_ray_failing_to_start_or_join_is_one_line(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    import sys
    import types

    fake = types.ModuleType("ray")
    fake.is_initialized = lambda: False  # type: ignore[attr-defined]

    def init(**kwargs: object) -> None:
        raise RuntimeError("Timed out while waiting for GCS to become available.\n  (a long Ray traceback)")

    fake.init = init  # type: ignore[attr-defined]
    monkeypatch.setitem(sys.modules, "ray", fake)
    argv = ["evaluate", "--policy", "greedy", "--scenario", "paper_rect", "--episodes", "2", "--ray", "10.0.0.9:6379"]
    message = refused(argv, capsys)
    assert "could not join the Ray cluster at '10.0.0.9:6379': RuntimeError: Timed out while waiting" in message
