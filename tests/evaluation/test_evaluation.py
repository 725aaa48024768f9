"""evaluate, the episode log, the statistics, the leaderboard and the command line."""

from __future__ import annotations

import json
import math
import os
import signal
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from cellular_ants_env.cli import main as cli
from cellular_ants_env.evaluation import EpisodeLog, evaluate, get_suite, suites
from cellular_ants_env.evaluation.log import record_key
from cellular_ants_env.evaluation.protocol import PROTOCOL_VERSION
from cellular_ants_env.evaluation.stats import aggregate, bootstrap, iqm, wilson

EPISODES = [("paper_rect", 0), ("paper_dynamic", 1), ("rects/1000000", 0), ("moving/1000001", 0)]


def strip(records: list[dict[str, Any]]) -> list[dict[str, Any]]:
    return [{k: v for k, v in r.items() if k not in ("versions", "commit")} for r in records]


def test_evaluate_gives_identical_records_with_one_and_two_workers() -> None:
    one = evaluate("ca_rules", [], episodes=EPISODES, workers=1)
    two = evaluate("ca_rules", [], episodes=EPISODES, workers=2)
    assert strip(one) == strip(two)
    assert [(r["scenario"], r["seed"]) for r in one] == EPISODES
    record = one[0]
    assert record["protocol"] == PROTOCOL_VERSION and record["backend"] == "grid"
    assert record["metrics"]["success"] and record["metrics"]["communications"] > 0
    assert set(record["versions"]) >= {"cellular_ants_env", "numpy", "pettingzoo"}
    assert record["params"]["n_robots"] == 10


def test_evaluate_product_of_scenarios_and_seeds() -> None:
    records = evaluate("greedy", ["paper_rect"], seeds=[0, 1, 2])
    assert [r["seed"] for r in records] == [0, 1, 2]


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"policy": "clever"}, "unknown policy 'clever'; allowed: random, greedy, ca_rules"),
        ({"policy": "nowhere.module:thing"}, "cannot be loaded"),
        ({"backend": "pymunk"}, "backend must be one of 'grid', 'physics'"),
        ({"workers": 0}, "workers must be >= 1"),
    ],
)
def test_evaluate_rejects_bad_input(kwargs: dict[str, Any], message: str) -> None:
    args: dict[str, Any] = {"policy": "ca_rules", "scenarios": ["paper_rect"], **kwargs}
    with pytest.raises(ValueError, match=message):
        evaluate(**args)


def test_protocol_suites() -> None:
    full = {s.name: s for s in suites()}
    assert len(full["paper"].episodes) == 60 and len(full["mixed"].episodes) == 100
    assert full["rects"].episodes[0] == ("rects/1000000", 0)
    assert len(get_suite("paper", quick=True).episodes) == 9
    assert {s.backend for s in full.values()} == {"grid", "physics"}
    assert full["webots"].backend == "physics" and len(full["webots"].episodes) == 30
    assert {sc for sc, _ in full["paper_physics"].episodes} == {sc for sc, _ in full["paper"].episodes}
    with pytest.raises(ValueError, match="suite must be one of 'paper', 'rects'"):
        get_suite("everything")


def test_protocol_versions_stay_reproducible_by_number() -> None:
    v1, v2, v3 = (suites(version=v) for v in ("1", "2", "3"))
    assert [s.name for s in v1] == ["paper", "rects", "ellipses", "mixed", "moving"]
    assert [s.name for s in v2] == [*(s.name for s in v1), "webots", "paper_physics"]
    assert [s.name for s in v3] == [
        *(s.name for s in v1),
        *("traps", "corridors", "mazes", "dense", "large", "teams"),
        *("webots", "paper_physics", "hard_physics"),
    ]
    by_name = {s.name: s for s in v3}
    for suite in v2:  # protocol 3 keeps every suite of protocol 2 as it was
        assert by_name[suite.name] == suite
    hard = by_name["hard_physics"]
    assert hard.backend == "physics" and len(hard.episodes) == 20
    assert {sc.split("/")[0] for sc, _ in hard.episodes} == {"traps", "corridors", "mazes", "dense", "teams"}
    assert all(len(by_name[f].episodes) == 100 for f in ("traps", "large", "teams"))
    with pytest.raises(ValueError, match="protocol version must be one of '1', '2', '3', '4'"):
        suites(version="5")
    with pytest.raises(ValueError, match="suite must be one of"):
        get_suite("traps", version="2")


def test_protocol_4_adds_the_kinds_an_ood_block_and_the_kinds_on_bodies() -> None:
    from cellular_ants_env.scenarios.procedural import KIND_FAMILIES, OOD_FAMILIES

    v3, v4 = suites(version="3"), suites(version="4")
    by_name = {s.name: s for s in v4}
    for suite in v3:  # every suite of protocol 3 as it was, but hard_physics, which grows
        if suite.name != "hard_physics":
            assert by_name[suite.name] == suite
    assert [s.name for s in v4 if s.name not in {x.name for x in v3}] == [*KIND_FAMILIES, *OOD_FAMILIES]
    assert [s.name for s in v4 if s.ood] == list(OOD_FAMILIES)
    assert all(len(by_name[f].episodes) == 100 and by_name[f].backend == "grid" for f in KIND_FAMILIES + OOD_FAMILIES)
    hard = by_name["hard_physics"]
    old = next(s for s in v3 if s.name == "hard_physics")
    assert hard.episodes[:20] == old.episodes and len(hard.episodes) == 20 + 2 * len(KIND_FAMILIES)


def test_no_suite_holds_a_validation_map() -> None:
    from cellular_ants_env.scenarios.procedural import VALIDATION_SEEDS

    for version in ("1", "2", "3", "4"):
        for suite in suites(version=version):
            for scenario, _ in suite.episodes:
                _, _, seed = scenario.partition("/")
                assert not seed or int(seed) not in VALIDATION_SEEDS, (version, suite.name, scenario)


def test_log_cuts_a_torn_line_and_never_duplicates(tmp_path: Path) -> None:
    path = tmp_path / "episodes.jsonl"
    log = EpisodeLog(path)
    records = evaluate("greedy", ["paper_rect"], seeds=[0, 1])
    for r in records:
        log.append(r)
    log.append(records[0])  # a duplicate is skipped
    log.close()  # one writer at a time: the lock goes with close()
    with open(path, "ab") as handle:
        handle.write(b'{"policy": "greedy", "scen')  # killed during a write
    again = EpisodeLog(path)
    assert len(again.records) == 2 and again.set_aside == 1
    assert path.read_bytes().endswith(b"\n")
    assert (tmp_path / "episodes.jsonl.corrupt").read_bytes() == b'{"policy": "greedy", "scen\n'
    again.append(evaluate("greedy", ["paper_rect"], seeds=[2])[0])
    lines = path.read_text().splitlines()
    assert len(lines) == 3 and all(json.loads(x) for x in lines)


def test_log_refuses_a_corrupt_middle_line(tmp_path: Path) -> None:
    path = tmp_path / "episodes.jsonl"
    good = evaluate("greedy", ["paper_rect"], seeds=[0])[0]
    path.write_text(json.dumps(good) + "\nnot json\n" + json.dumps(good) + "\n")
    with pytest.raises(ValueError, match="line 2 is not a JSON record"):
        EpisodeLog(path)


@pytest.mark.slow
def test_killed_leaderboard_resumes_with_one_record_per_episode(tmp_path: Path) -> None:
    out = tmp_path / "results"
    cmd = [
        sys.executable,
        "-m",
        "cellular_ants_env.cli",
        "leaderboard",
        "--quick",
        "--workers",
        "1",
        "--policies",
        "random",
        "greedy",
        "--out",
        str(out),
        "--no-progress",
        "--no-plots",
    ]
    proc = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    log = out / "episodes.jsonl"
    deadline = time.time() + 60
    while time.time() < deadline and (not log.exists() or len(log.read_bytes().splitlines()) < 15):
        time.sleep(0.05)
    os.kill(proc.pid, signal.SIGKILL)
    proc.wait()
    partial = len(log.read_bytes().splitlines())
    expected = 3 * sum(len(s.episodes) for s in suites(quick=True))  # and the planner, which protocol 4 adds
    assert 0 < partial < expected  # killed mid-way
    subprocess.run(cmd, check=True, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    records = EpisodeLog(log).records
    keys = [record_key(r) for r in records]
    assert len(keys) == len(set(keys)) == expected
    assert (out / "LEADERBOARD_quick.md").exists() and (out / "LEADERBOARD_quick.csv").exists()


def test_iqm_and_intervals_on_known_data() -> None:
    assert iqm(np.arange(1, 9)) == pytest.approx(4.5)  # mean of 3, 4, 5, 6
    assert iqm(np.array([0, 0, 0, 1, 1, 1, 1, 100.0])) == pytest.approx(0.75)
    flat = bootstrap([np.full(10, 0.5)], "iqm")
    assert (flat.value, flat.low, flat.high) == (0.5, 0.5, 0.5)
    rng = np.random.default_rng(0)
    data = rng.normal(2.0, 1.0, size=400)
    est = bootstrap([data], "mean")
    half = 1.96 * data.std(ddof=1) / np.sqrt(len(data))
    assert est.low == pytest.approx(data.mean() - half, abs=0.03)
    assert est.high == pytest.approx(data.mean() + half, abs=0.03)
    strat = bootstrap([np.zeros(5), np.ones(5)], "mean")  # each stratum constant: no variance
    assert (strat.value, strat.low, strat.high) == (0.5, 0.5, 0.5)
    again = bootstrap([data], "mean")
    assert (again.low, again.high) == (est.low, est.high)  # seeded


def fixture_record(policy: str, suite: str, scenario: str, success: float) -> dict[str, Any]:
    metrics = {
        "success": success,
        "makespan_ratio": 1.0,
        "collisions": 0,
        "path_efficiency": 1.0,
        "formation_error": 0.0,
    }
    return {"policy": policy, "suite": suite, "scenario": scenario, "metrics": metrics}


def test_aggregate_fixture_records() -> None:
    records = [fixture_record("a", "s", f"map/{i}", float(i % 2)) for i in range(8)]
    records += [fixture_record("b", "s", "x", 1.0) for _ in range(4)]
    rows = {r["policy"]: r for r in aggregate(records)}
    assert rows["a"]["episodes"] == 8 and rows["a"]["distinct"] == 8  # 8 maps
    assert rows["b"]["distinct"] == 1  # one map, one outcome, 4 episodes
    a = rows["a"]["success"]["mean"]
    assert a.value == pytest.approx(0.5)
    assert (a.low, a.high) == pytest.approx(wilson_by_hand(4, 8))
    b = rows["b"]["success"]["mean"]  # 4 of 4: the interval does not collapse to [1, 1]
    assert b.value == 1.0 and b.high == pytest.approx(1.0) and b.low == pytest.approx(wilson_by_hand(4, 4)[0])
    assert b.low < 0.6
    assert "iqm" not in rows["a"]["success"]  # a proportion has no IQM
    assert set(rows["a"]["collisions"]) == {"mean", "iqm"}


def wilson_by_hand(k: int, n: int) -> tuple[float, float]:
    """The Wilson score interval written out: (p + z^2/2n -+ z sqrt(p(1-p)/n + z^2/4n^2)) / (1 + z^2/n)."""
    z = 1.959963984540054
    p = k / n
    centre = p + z * z / (2 * n)
    half = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n))
    return (centre - half) / (1 + z * z / n), (centre + half) / (1 + z * z / n)


def test_wilson_golden_values() -> None:
    # 100 of 100: [0.9630, 1]; 97 of 100: [0.9155, 0.9897]; 0 of 20: [0, 0.1611] (by hand above)
    for k, n, low, high in ((100, 100, 0.96300, 1.0), (97, 100, 0.91548, 0.98974), (0, 20, 0.0, 0.16113)):
        est = wilson(k, n)
        assert est.value == k / n
        assert (est.low, est.high) == pytest.approx((low, high), abs=5e-5)
        assert (est.low, est.high) == pytest.approx(wilson_by_hand(k, n))
    with pytest.raises(ValueError, match="successes must lie in 0..5"):
        wilson(6, 5)
    with pytest.raises(ValueError, match="trials must be at least 1"):
        wilson(0, 0)


def test_cli_commands_on_tiny_settings(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    gif = tmp_path / "demo.gif"
    assert cli(["demo", "--gif", str(gif)]) == 0
    assert gif.stat().st_size > 0 and "success_rate" in capsys.readouterr().out
    log = tmp_path / "eval.jsonl"
    assert cli(["evaluate", "--scenario", "paper_rect", "--episodes", "2", "--out", str(log), "--no-progress"]) == 0
    assert len(log.read_text().splitlines()) == 2
    assert cli(["bench", "--steps", "200"]) == 0
    assert "env-steps/s" in capsys.readouterr().out
    mp4 = tmp_path / "episode.mp4"
    assert cli(["render", "--episode", str(log), "--index", "1", "--out", str(mp4)]) == 0
    assert mp4.stat().st_size > 0


@pytest.mark.parametrize(
    ("argv", "message"),
    [
        (["demo", "--scenario", "paper_triangle"], "unknown scenario 'paper_triangle'; allowed: paper_rect"),
        (["evaluate", "--policy", "genius"], "unknown policy 'genius'; allowed: random, greedy, ca_rules"),
        (["evaluate", "--suite", "all"], "suite must be one of 'paper', 'rects'"),
        (["render", "--out", "film.avi"], "--out: must end in one of .gif, .mp4"),
        (["leaderboard", "--protocol", "5"], "argument --protocol: invalid choice: '5'"),
    ],
)
def test_cli_errors_list_the_valid_names(argv: list[str], message: str, capsys: pytest.CaptureFixture[str]) -> None:
    with pytest.raises(SystemExit) as exit_info:
        cli(argv)
    assert exit_info.value.code == 2
    assert message in capsys.readouterr().err


def test_cli_help_everywhere(capsys: pytest.CaptureFixture[str]) -> None:
    for command in ([], ["demo"], ["evaluate"], ["leaderboard"], ["bench"], ["render"]):
        with pytest.raises(SystemExit) as exit_info:
            cli([*command, "--help"])
        assert exit_info.value.code == 0
        assert "usage: cellular-ants" in capsys.readouterr().out


def test_physics_records_carry_their_backend_and_contacts() -> None:
    (record,) = evaluate("greedy", ["paper_rect"], seeds=[0], backend="physics")
    assert record["backend"] == "physics" and record["protocol"] == PROTOCOL_VERSION == "4"
    metrics = record["metrics"]
    assert metrics["collisions"] == metrics["obstacle_contacts"] + metrics["robot_contacts"]
    assert metrics["sim_seconds"] == pytest.approx(1.5 * metrics["steps"])  # 78 mm cells: 1.5 s a step


@pytest.mark.slow
def test_an_earlier_protocol_runs_by_number(tmp_path: Path) -> None:
    from cellular_ants_env.evaluation.leaderboard import run_leaderboard

    rows = run_leaderboard(tmp_path, ("random",), quick=True, version="1", progress=False, plots=False)
    assert {r["suite"] for r in rows} == {"paper", "rects", "ellipses", "mixed", "moving"}
    records = [json.loads(line) for line in (tmp_path / "episodes.jsonl").read_text().splitlines()]
    assert len(records) == 9 + 4 * 10 and {r["protocol"] for r in records} == {"1"}
    # a quick run of an earlier protocol never writes over the full table's or the current protocol's files
    table = (tmp_path / "LEADERBOARD_v1_quick.md").read_text()
    assert table.startswith("Protocol 1 (QUICK: ") and "| random | paper | 9 | " in table
    assert not (tmp_path / "LEADERBOARD.md").exists() and not (tmp_path / "LEADERBOARD_quick.md").exists()
    header = (tmp_path / "LEADERBOARD_v1_quick.csv").read_text().splitlines()[0].split(",")
    assert header[:8] == [
        "policy",
        "suite",
        "episodes",
        "seeds",
        "distinct",
        "success_rate",
        "success_low",
        "success_high",
    ]
    with pytest.raises(ValueError, match="protocol version must be one of '1', '2', '3', '4'"):
        run_leaderboard(tmp_path / "other", ("random",), version="9")
    assert not (tmp_path / "other").exists()  # refused before anything is written


def test_the_leaderboard_command_writes_into_the_current_directory_by_default(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    from cellular_ants_env.cli import build_parser, main

    assert build_parser().parse_args(["leaderboard"]).out == Path("leaderboard")
    monkeypatch.chdir(tmp_path)
    argv = ["leaderboard", "--quick", "--policies", "random", "--protocol", "1", "--no-progress", "--no-plots"]
    assert main(argv) == 0
    printed = capsys.readouterr()
    assert printed.err.startswith("policies: random (chosen with --policies); output: leaderboard")
    assert "Protocol 1 (QUICK: " in printed.out
    written = sorted(p.name for p in (tmp_path / "leaderboard").iterdir())
    assert written == [
        "LEADERBOARD_v1_quick.csv",
        "LEADERBOARD_v1_quick.md",
        "episodes.jsonl",
    ]  # an earlier protocol: named so


def test_the_default_policies_say_when_the_learned_baselines_are_left_out(monkeypatch: pytest.MonkeyPatch) -> None:
    import importlib.util

    from cellular_ants_env.evaluation import runner

    assert runner.left_out(runner.DEFAULT_POLICIES) is None or "left out" in str(
        runner.left_out(runner.DEFAULT_POLICIES)
    )
    real = importlib.util.find_spec
    monkeypatch.setattr(importlib.util, "find_spec", lambda name, *a: None if name == "torch" else real(name, *a))
    defaults = runner.default_policies()
    assert defaults == ("random", "greedy", "ca_rules", "ca_rules_paper", "pibt", "planner")
    assert runner.left_out(defaults) == "the learned baselines are left out: torch (the [train] extra) is not installed"
