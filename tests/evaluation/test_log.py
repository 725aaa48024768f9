"""The episode log's guarantees: one writer at a time, nothing lost, nothing counted twice,
bad files refused with one line before any episode runs; pool workers die with their parent."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

import pytest

from cellular_ants_env.cli import main
from cellular_ants_env.evaluation.log import EpisodeLog, LogError

ROOT = str(Path(__file__).resolve().parents[2])


def record(seed: int, **extra: Any) -> dict[str, Any]:
    return {
        "protocol": "2",
        "policy": "greedy",
        "checkpoint": None,
        "suite": "paper",
        "scenario": "paper_rect",
        "seed": seed,
        "backend": "grid",
        "metrics": {"success": False, "makespan": 100, "collisions": 0},
        **extra,
    }


def line(r: dict[str, Any]) -> str:
    return json.dumps(r, sort_keys=True) + "\n"


def test_a_complete_last_record_without_its_newline_is_kept(tmp_path: Path) -> None:
    path = tmp_path / "episodes.jsonl"
    path.write_text(line(record(0)) + line(record(1)).rstrip("\n"))
    with EpisodeLog(path) as log:
        assert [r["seed"] for r in log.records] == [0, 1] and log.set_aside == 0
        log.append(record(2))
    assert [json.loads(x)["seed"] for x in path.read_text().splitlines()] == [0, 1, 2]


def test_a_torn_last_line_is_moved_aside_never_dropped(tmp_path: Path) -> None:
    path = tmp_path / "episodes.jsonl"
    torn = line(record(1))[:40]
    path.write_text(line(record(0)) + torn)
    with EpisodeLog(path) as log:
        assert [r["seed"] for r in log.records] == [0] and log.set_aside == 1
    assert path.read_text() == line(record(0))
    assert (tmp_path / "episodes.jsonl.corrupt").read_text() == torn + "\n"


def test_duplicates_are_counted_once_and_reported(tmp_path: Path) -> None:
    path = tmp_path / "episodes.jsonl"
    path.write_text(line(record(0)) + line(record(1)) + line(record(0, commit="later")) + line(record(1)))
    with EpisodeLog(path) as log:
        assert [r["seed"] for r in log.records] == [0, 1] and log.duplicates == 2
        assert "commit" not in log.records[0]  # the first record wins
        log.append(record(1))  # already logged: not written again
    assert len(path.read_text().splitlines()) == 4


def test_a_second_writer_gets_a_message_not_a_hang(tmp_path: Path) -> None:
    path = tmp_path / "episodes.jsonl"
    holder = subprocess.Popen(
        [
            sys.executable,
            "-c",
            "import sys, time; sys.path.insert(0, sys.argv[2]);"
            "from cellular_ants_env.evaluation.log import EpisodeLog; log = EpisodeLog(sys.argv[1]);"
            "print('locked', flush=True); time.sleep(30)",
            str(path),
            ROOT,
        ],
        stdout=subprocess.PIPE,
        text=True,
    )
    try:
        assert holder.stdout is not None and holder.stdout.readline().strip() == "locked"
        started = time.monotonic()
        with pytest.raises(LogError, match="being written by another process"):
            EpisodeLog(path, lock_timeout=0.3)
        assert time.monotonic() - started < 5
    finally:
        holder.kill()
        holder.wait()
    with EpisodeLog(path, lock_timeout=2) as log:  # the lock died with its holder
        log.append(record(0))


@pytest.mark.parametrize(
    ("content", "message"),
    [
        ("[1, 2]\n", "line 1 is not a record"),
        ("[" * 100000 + "\n", "line 1 is not a JSON record"),
        (json.dumps({k: v for k, v in record(0).items() if k != "metrics"}) + "\n", "line 1 has no metrics"),
        (
            line(record(0))
            + json.dumps(record(1, metrics={"success": False, "collisions": 0, "makespan": "long"}))
            + "\n",
            "line 2: metric 'makespan' must be a number",
        ),
        (line(record(0)) + "{oops\n" + line(record(1)), "line 2 is not a JSON record"),
        # crafted records: each used to crash later, or to count wrongly
        (line(record(0, policy=["greedy"])), r"line 1: policy must be a str, got \['greedy'\]"),
        (line({**record(0), "seed": True}), "line 1: seed must be a int, got True"),
        (line({**record(0), "seed": -3}), "line 1: seed must be >= 0"),
        (line(record(0, checkpoint=7)), "line 1: checkpoint must be a str or null, got 7"),
        (line(record(0, suite="")), "line 1: suite must be 1..1000 characters"),
        (line(record(0, metrics={})), "line 1: metrics has no success, collisions"),
        (line(record(0, metrics={"success": 7.0, "collisions": 0})), "metric 'success' must be true or false, got 7.0"),
        (line(record(0, metrics={"success": True, "collisions": True})), "metric 'collisions' must be a number"),
        (
            '{"protocol": "2", "policy": "g", "scenario": "s", "seed": 0, "metrics": {"success": true, '
            '"collisions": NaN}}\n',
            "metric 'collisions' must be a finite number, got nan",
        ),
        (
            '{"protocol": "2", "policy": "g", "scenario": "s", "seed": 0, "metrics": {"success": true, '
            '"collisions": Infinity}}\n',
            "must be a finite number, got inf",
        ),
        (line(record(0, metrics={"success": True, "collisions": 0, "success_rate": 1.5})), "must lie in 0..1"),
        ('{"seed": ' + "7" * 5000 + "}\n", "line 1 is not a JSON record"),
    ],
)
def test_bad_lines_are_named_with_their_number(tmp_path: Path, content: str, message: str) -> None:
    path = tmp_path / "episodes.jsonl"
    path.write_text(content)
    with pytest.raises(LogError, match=message) as err:
        EpisodeLog(path)
    assert str(path) in str(err.value) and "\n" not in str(err.value)


def test_paths_that_are_no_log_are_refused_at_once(tmp_path: Path) -> None:
    with pytest.raises(LogError, match="is not a regular file"):
        EpisodeLog("/dev/zero")
    with pytest.raises(LogError, match="is not a regular file"):
        EpisodeLog(tmp_path)
    (tmp_path / "a_file").write_text("x")
    with pytest.raises(LogError, match="cannot be written"):
        EpisodeLog(tmp_path / "a_file" / "sub" / "episodes.jsonl")


def test_a_corrupt_log_stops_the_leaderboard_before_any_episode(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "lb"
    out.mkdir()
    (out / "episodes.jsonl").write_text("[1, 2]\n")
    started = time.monotonic()
    with pytest.raises(SystemExit) as exit_info:
        main(["leaderboard", "--quick", "--out", str(out), "--no-progress", "--no-plots", "--policies", "random"])
    err = capsys.readouterr().err
    assert exit_info.value.code == 2 and "episodes.jsonl: line 1 is not a record" in err
    assert "Traceback" not in err and time.monotonic() - started < 5
    assert (out / "episodes.jsonl").read_text() == "[1, 2]\n" and not (out / "LEADERBOARD_quick.md").exists()


WORKERS = """
import sys
sys.path.insert(0, {root!r})
from cellular_ants_env.evaluation.runner import evaluate
evaluate("ca_rules", ["webots_rect"], seeds=range(40), backend="physics", workers=2)
"""


@pytest.mark.slow
def test_pool_workers_exit_when_their_parent_is_killed() -> None:
    parent = subprocess.Popen([sys.executable, "-c", WORKERS.format(root=ROOT)])
    try:
        workers: list[int] = []
        deadline = time.monotonic() + 30
        while len(workers) < 2 and time.monotonic() < deadline:
            time.sleep(0.2)
            out = subprocess.run(["pgrep", "-P", str(parent.pid)], capture_output=True, text=True).stdout
            workers = [int(p) for p in out.split()]
        assert len(workers) >= 2, "the pool did not start"
        time.sleep(1.0)  # the workers are busy with episodes
        os.kill(parent.pid, signal.SIGKILL)
        parent.wait()
        deadline = time.monotonic() + 10
        alive = workers
        while alive and time.monotonic() < deadline:
            time.sleep(0.2)
            alive = [p for p in workers if _alive(p)]
        assert not alive, f"workers {alive} outlived their parent"
    finally:
        if parent.poll() is None:
            parent.kill()


def _alive(pid: int) -> bool:
    try:
        with open(f"/proc/{pid}/stat") as stat:
            return stat.read().split(")")[-1].split()[0] != "Z"  # a zombie has exited
    except FileNotFoundError:
        return False
