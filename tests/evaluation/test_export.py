"""``cellular-ants leaderboard --export marl-eval FILE``: the records in marl-eval's JSON shape."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import pytest

from cellular_ants_env.cli import main as cli
from cellular_ants_env.evaluation.export import marl_eval


def _record(policy: str, suite: str, scenario: str, success: bool, collisions: int, **extra: Any) -> dict[str, Any]:
    return {
        "policy": policy,
        "checkpoint": extra.pop("checkpoint", None),
        "suite": suite,
        "scenario": scenario,
        "seed": extra.pop("seed", 0),
        "metrics": {"success": success, "collisions": collisions, "note": "x", **extra},
    }


def test_the_shape_by_hand() -> None:
    """Only the metrics every record has (not ``makespan``, not the text ``note``); a run per seed."""
    records = [
        _record("ppo/seed1", "traps", "traps/2", False, 4),
        _record("ppo/seed0", "traps", "traps/2", True, 0),
        _record("ppo/seed0", "traps", "traps/1", True, 1),
        _record("ppo/seed1", "traps", "traps/1", True, 2),
        _record("ca_rules", "traps", "traps/1", True, 0, makespan=30),
        _record("ca_rules", "paper", "paper_rect", True, 0, makespan=50, seed=1),
        _record("ca_rules", "paper", "paper_rect", False, 3, makespan=99, seed=0),
    ]
    assert marl_eval(records) == {
        "cellular_ants": {
            "paper": {
                "ca_rules": {
                    "run_0": {
                        "step_0": {
                            "step_count": 0,
                            "collisions": [3.0, 0.0],
                            "success": [0.0, 1.0],
                        },
                        "absolute_metrics": {"collisions": [3.0, 0.0], "success": [0.0, 1.0]},
                    }
                }
            },
            "traps": {
                "ca_rules": {
                    "run_0": {
                        "step_0": {"step_count": 0, "collisions": [0.0], "success": [1.0]},
                        "absolute_metrics": {"collisions": [0.0], "success": [1.0]},
                    }
                },
                "ppo": {  # one run per training seed, episodes in (scenario, seed) order
                    "run_0": {
                        "step_0": {"step_count": 0, "collisions": [1.0, 0.0], "success": [1.0, 1.0]},
                        "absolute_metrics": {"collisions": [1.0, 0.0], "success": [1.0, 1.0]},
                    },
                    "run_1": {
                        "step_0": {"step_count": 0, "collisions": [2.0, 4.0], "success": [1.0, 0.0]},
                        "absolute_metrics": {"collisions": [2.0, 4.0], "success": [1.0, 0.0]},
                    },
                },
            },
        }
    }


def test_the_cli_writes_every_episode_of_the_table(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    out, export = tmp_path / "lb", tmp_path / "marl.json"
    args = ["leaderboard", "--quick", "--protocol", "1", "--policies", "greedy", "--workers", "1"]
    assert cli([*args, "--out", str(out), "--no-progress", "--no-plots", "--export", "marl-eval", str(export)]) == 0
    data = json.loads(export.read_text())["cellular_ants"]
    logged = [json.loads(line) for line in (out / "episodes.jsonl").read_text().splitlines()]
    assert set(data) == {r["suite"] for r in logged}
    for suite, algorithms in data.items():
        runs = algorithms["greedy"]
        assert list(runs) == ["run_0"]
        episodes = sorted((r for r in logged if r["suite"] == suite), key=lambda r: (r["scenario"], r["seed"]))
        assert runs["run_0"]["absolute_metrics"]["success"] == [float(r["metrics"]["success"]) for r in episodes]
        assert runs["run_0"]["step_0"]["step_count"] == 0


@pytest.mark.parametrize(
    ("export", "message"),
    [
        (["csv", "x.json"], "export format must be one of 'marl-eval'; got 'csv'"),
        (["marl-eval", "no/such/folder/x.json"], "its folder does not exist"),
    ],
)
def test_a_bad_export_is_refused_before_anything_runs(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], export: list[str], message: str
) -> None:
    out = tmp_path / "lb"
    with pytest.raises(SystemExit) as exit_info:
        cli(["leaderboard", "--quick", "--policies", "greedy", "--out", str(out), "--export", *export])
    assert exit_info.value.code == 2
    assert message in capsys.readouterr().err
    assert not out.exists()
