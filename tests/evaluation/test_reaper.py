"""The watchdog that stops a dead driver's Ray processes: here with plain processes (Linux)."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import pytest

from cellular_ants_env.evaluation import reaper

pytestmark = pytest.mark.skipif(not Path("/proc/self/stat").exists(), reason="the watchdog reads /proc")

#: A driver: one child of its own before "Ray" starts (not to be touched), then two processes
#: started as Ray starts its own (one with a child of its own), the watchdog, then it waits.
DRIVER = textwrap.dedent(
    """
    import subprocess, sys, time
    from cellular_ants_env.evaluation import reaper
    sleep = [sys.executable, "-c", "import time; time.sleep(600)"]
    mine = subprocess.Popen(sleep)
    before = reaper.descendants(__import__("os").getpid())
    ray_like = [subprocess.Popen(sleep), subprocess.Popen([sys.executable, "-c",
        "import subprocess, sys, time; subprocess.Popen([sys.executable, '-c', 'import time; time.sleep(600)']);"
        " time.sleep(600)"])]
    time.sleep(0.5)  # the grandchild is up
    watchdog = reaper.start(before)
    watched = [p for p in reaper.descendants(__import__("os").getpid()) if p not in set(before)]
    print(mine.pid, " ".join(f"{p}:{t}" for p, t in watched if p != watchdog.pid), flush=True)
    time.sleep(600)
    """
)


def _gone(stamps: list[reaper.Stamp], seconds: float) -> bool:
    deadline = time.monotonic() + seconds
    while reaper.alive(stamps) and time.monotonic() < deadline:
        time.sleep(0.05)
    return not reaper.alive(stamps)


def test_a_killed_driver_leaves_none_of_the_watched_processes_and_keeps_its_own() -> None:
    driver = subprocess.Popen([sys.executable, "-c", DRIVER], stdout=subprocess.PIPE, text=True)
    assert driver.stdout is not None
    mine_text, watched_text = driver.stdout.readline().split(" ", 1)
    watched = [(int(p), int(t)) for p, t in (w.split(":") for w in watched_text.split())]
    mine = int(mine_text)
    mine_stamp = [(mine, reaper.start_time(mine) or -1)]
    try:
        assert len(watched) == 3, watched  # two children and a grandchild
        assert reaper.alive(watched) == watched
        driver.send_signal(signal.SIGKILL)
        driver.wait()
        assert _gone(watched, 10.0), reaper.alive(watched)
        assert reaper.alive(mine_stamp) == mine_stamp  # the driver's own child was not Ray's
    finally:
        for pid, _ in reaper.alive(watched + mine_stamp):
            os.kill(pid, signal.SIGKILL)


def test_release_after_a_clean_shutdown_stops_what_is_left() -> None:
    before = reaper.descendants(os.getpid())
    child = subprocess.Popen([sys.executable, "-c", "import time; time.sleep(600)"])
    try:
        watchdog = reaper.start(before)
        assert watchdog is not None
        stamp = [(child.pid, reaper.start_time(child.pid) or -1)]
        reaper.release(watchdog)
        assert watchdog.returncode == 0
        assert _gone(stamp, 5.0)
    finally:
        child.kill()
        child.wait()


def test_a_pid_given_to_another_process_is_left_alone() -> None:
    child = subprocess.Popen([sys.executable, "-c", "import time; time.sleep(600)"])
    try:
        true_start = reaper.start_time(child.pid)
        assert true_start is not None
        assert reaper.stop([(child.pid, true_start + 1)], grace=0.1) == []  # not the process it was
        assert reaper.alive([(child.pid, true_start)]) == [(child.pid, true_start)]
    finally:
        child.kill()
        child.wait()
    assert reaper.start_time(child.pid) is None or reaper.start_time(child.pid) != true_start


def test_nothing_to_watch_starts_no_watchdog() -> None:
    assert reaper.start(reaper.descendants(os.getpid())) is None
