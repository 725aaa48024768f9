"""Episodes as Ray tasks: the same records as a local run, a killed worker's episodes retried."""

from __future__ import annotations

import os
import signal
import threading
from typing import Any

import pytest

pytest.importorskip("ray")

from cellular_ants_env.evaluation.distributed import ray_records
from cellular_ants_env.evaluation.runner import evaluate

EPISODES = [("paper_rect", 0), ("rects/1000000", 0), ("paper_dynamic", 1), ("traps/1000002", 0), ("mazes/1000001", 0)]


@pytest.mark.slow
def test_ray_gives_the_records_of_a_local_run_in_order() -> None:
    local = evaluate("ca_rules", [], episodes=EPISODES, workers=2, suite="s")
    remote = evaluate("ca_rules", [], episodes=EPISODES, workers=2, suite="s", executor="ray")
    assert remote == local


@pytest.mark.slow
def test_a_killed_worker_is_restarted_and_its_episode_run_again() -> None:
    jobs = [("ca_rules", name, seed, "grid", None, None, "3") for name, seed in EPISODES * 3]
    killed: list[int] = []

    def kill_one_soon(actors: list[Any]) -> None:
        import ray

        pid = ray.get(actors[0].pid.remote())

        def kill() -> None:
            os.kill(pid, signal.SIGKILL)
            killed.append(pid)

        threading.Timer(0.3, kill).start()

    records = list(ray_records(jobs, workers=2, on_actors=kill_one_soon))
    assert killed, "the worker was not killed"
    with pytest.raises(ProcessLookupError):
        os.kill(killed[0], 0)  # it is gone
    assert records == evaluate("ca_rules", [], episodes=EPISODES * 3, protocol="3")


def test_bad_executor_arguments_are_refused() -> None:
    with pytest.raises(ValueError, match="executor must be one of 'processes', 'ray'"):
        evaluate("ca_rules", ["paper_rect"], executor="dask")
    with pytest.raises(ValueError, match="ray_address='auto' needs executor='ray'"):
        evaluate("ca_rules", ["paper_rect"], ray_address="auto")


@pytest.mark.slow
def test_the_cli_with_ray_writes_what_it_writes_without(tmp_path: Any) -> None:
    from cellular_ants_env.cli import main as cli

    common = ["--quick", "--policies", "random", "greedy", "--protocol", "1", "--no-progress", "--no-plots"]
    assert cli(["leaderboard", *common, "--workers", "2", "--out", str(tmp_path / "local")]) == 0
    assert cli(["leaderboard", *common, "--workers", "2", "--ray", "--out", str(tmp_path / "ray")]) == 0
    local = (tmp_path / "local" / "episodes.jsonl").read_text()
    assert (tmp_path / "ray" / "episodes.jsonl").read_text() == local and len(local.splitlines()) == 2 * 49
    table = "LEADERBOARD_v1_quick.md"
    assert (tmp_path / "ray" / table).read_text() == (tmp_path / "local" / table).read_text()
    out = tmp_path / "eval.jsonl"
    assert (
        cli(["evaluate", "--scenario", "paper_rect", "--episodes", "3", "--ray", "--out", str(out), "--no-progress"])
        == 0
    )
    assert len(out.read_text().splitlines()) == 3


#: A driver that starts a local Ray instance with two actors, prints every process below it,
#: and waits to be killed.
KILLED_DRIVER = """
import os, time
from cellular_ants_env.evaluation import reaper
from cellular_ants_env.evaluation.distributed import RaySession
with RaySession(2):
    watched = [f"{p}:{t}" for p, t in reaper.descendants(os.getpid())]
    print(" ".join(watched), flush=True)
    time.sleep(600)
"""


@pytest.mark.slow
def test_no_ray_process_outlives_a_killed_driver() -> None:
    """Ray's dashboard and runtime-env agents outlived a SIGKILLed driver by a minute or more;
    the watchdog of a local instance stops every process of it within seconds."""
    import subprocess
    import sys
    import time

    from cellular_ants_env.evaluation import reaper

    driver = subprocess.Popen([sys.executable, "-c", KILLED_DRIVER], stdout=subprocess.PIPE, text=True)
    assert driver.stdout is not None
    line = driver.stdout.readline()
    stamps = [(int(p), int(t)) for p, t in (w.split(":") for w in line.split())]
    try:
        assert len(stamps) >= 4, line  # the GCS, the raylet, its agents, the actors, the watchdog
        driver.send_signal(signal.SIGKILL)
        driver.wait()
        deadline = time.monotonic() + 20
        while reaper.alive(stamps) and time.monotonic() < deadline:
            time.sleep(0.2)
        assert reaper.alive(stamps) == []
    finally:
        for pid, _ in reaper.alive(stamps):
            os.kill(pid, signal.SIGKILL)
