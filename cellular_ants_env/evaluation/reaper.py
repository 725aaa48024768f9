"""A watchdog that stops the local Ray instance a driver started when the driver dies.

A local ``ray.init()`` starts the GCS, the raylet and their helpers as children of the driver.
If the driver is killed (``SIGKILL``, an out-of-memory kill, a closed terminal), the raylet and
the GCS go with it but Ray's dashboard and runtime-env agents wait on them for a minute or more
before they exit. :func:`start` spawns this module as a small process that holds one end of a
pipe: when the pipe closes (the driver exited, however it did), it sends ``SIGTERM``, then
``SIGKILL``, to each process of the instance that is still the process it was (same pid and
start time: a pid the system gave to another process since is left alone).

Linux only (it reads ``/proc``); elsewhere :func:`start` does nothing.
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

#: A process as the watchdog knows it: (pid, start time in clock ticks since boot).
Stamp = tuple[int, int]
#: Seconds between ``SIGTERM`` and ``SIGKILL``.
GRACE_SECONDS = 2.0
PROC = Path("/proc")


def start_time(pid: int) -> int | None:
    """The start time of process ``pid`` (field 22 of ``/proc/PID/stat``), None if it is gone
    or has exited and waits to be reaped (a zombie)."""
    try:
        stat = (PROC / str(pid) / "stat").read_text()
    except OSError:
        return None
    # the command name (field 2) is in parentheses and may hold spaces: split after it
    fields = stat[stat.rindex(")") + 2 :].split()
    if fields[0] in ("Z", "X"):  # exited
        return None
    return int(fields[19])


def children(pid: int) -> list[int]:
    """The pids whose parent is ``pid``."""
    found: list[int] = []
    for task in (PROC / str(pid) / "task").glob("*/children"):
        try:
            found.extend(int(p) for p in task.read_text().split())
        except OSError:
            continue
    return found


def descendants(pid: int) -> list[Stamp]:
    """Every process below ``pid`` (children, their children, ...), stamped."""
    out: list[Stamp] = []
    todo = children(pid)
    while todo:
        child = todo.pop()
        stamp = start_time(child)
        if stamp is not None:
            out.append((child, stamp))
            todo.extend(children(child))
    return out


def alive(stamps: list[Stamp]) -> list[Stamp]:
    """The processes of ``stamps`` that are still the processes they were."""
    return [(pid, t) for pid, t in stamps if start_time(pid) == t]


def stop(stamps: list[Stamp], grace: float = GRACE_SECONDS) -> list[Stamp]:
    """``SIGTERM`` the processes of ``stamps`` still alive, ``SIGKILL`` those left after
    ``grace`` seconds; the ones that could not be signalled are returned."""
    for sig, wait in ((signal.SIGTERM, grace), (signal.SIGKILL, 0.5)):
        for pid, _ in alive(stamps):
            try:
                os.kill(pid, sig)
            except OSError:
                continue
        deadline = time.monotonic() + wait
        while alive(stamps) and time.monotonic() < deadline:
            time.sleep(0.05)
    return alive(stamps)


def start(before: list[Stamp]) -> subprocess.Popen[bytes] | None:
    """A watchdog over the processes now below this one that were not in ``before`` (what
    :func:`descendants` gave before Ray started: the caller's own children are never touched);
    None where there is no ``/proc`` or nothing to watch. Keep the returned process: its pipe
    closes when this process exits, or at :func:`release`."""
    if not (PROC / "self" / "stat").exists():
        return None
    known = set(before)
    stamps = [stamp for stamp in descendants(os.getpid()) if stamp not in known]
    if not stamps:
        return None
    args = [f"{pid}:{t}" for pid, t in stamps]
    return subprocess.Popen(
        [sys.executable, "-m", "cellular_ants_env.evaluation.reaper", *args],
        stdin=subprocess.PIPE,
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
        start_new_session=True,  # a signal to the driver's process group does not stop the watchdog
        close_fds=True,
    )


def release(watchdog: subprocess.Popen[bytes] | None) -> None:
    """End ``watchdog`` now (after a clean shutdown): close its pipe and wait for it."""
    if watchdog is None:
        return
    if watchdog.stdin is not None:
        watchdog.stdin.close()
    try:
        watchdog.wait(timeout=10)
    except subprocess.TimeoutExpired:
        watchdog.kill()


def _main(argv: list[str]) -> int:
    stamps = [(int(pid), int(t)) for pid, t in (arg.split(":") for arg in argv)]
    sys.stdin.buffer.read()  # returns at EOF: the driver closed the pipe or is gone
    stop(stamps)
    return 0


if __name__ == "__main__":
    sys.exit(_main(sys.argv[1:]))
