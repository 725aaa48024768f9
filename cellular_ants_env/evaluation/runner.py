"""``evaluate``: run a policy on episodes, in parallel worker processes, to per-episode records.

An episode is a pure function of (policy, scenario, seed): records are identical whatever the
number of workers, and come back in the order of the episodes asked for.
"""

from __future__ import annotations

import ctypes
import importlib.util
import os
import signal
import sys
import threading
import time
from collections.abc import Callable, Iterable, Sequence
from concurrent.futures import ProcessPoolExecutor
from itertools import product
from typing import Any

from tqdm import tqdm

from cellular_ants_env.backends import BACKEND_NAMES
from cellular_ants_env.errors import check_choice, check_int
from cellular_ants_env.evaluation.episode import (
    policy_factory,
    run_episode,
)
from cellular_ants_env.evaluation.protocol import PROTOCOL_VERSION, PROTOCOL_VERSIONS
from cellular_ants_env.training.shipped import LEARNED, shipped_checkpoint


def default_policies() -> tuple[str, ...]:
    """random, greedy, the CA rules (extended, and the paper's alone), the planners (``pibt``,
    ``planner``) and each learned baseline whose shipped checkpoints are all there, when torch
    (the ``[train]`` extra) is installed."""
    base = ("random", "greedy", "ca_rules", "ca_rules_paper", "pibt", "planner")
    if importlib.util.find_spec("torch") is None:
        return base
    learned = [
        name for name, seeds in LEARNED.items() if all(shipped_checkpoint(name, seed).is_file() for seed in seeds)
    ]
    return (*base, *learned)


#: The policies the leaderboard ranks by default.
DEFAULT_POLICIES = default_policies()


def left_out(defaults: tuple[str, ...]) -> str | None:
    """Why a learned baseline is not among ``defaults`` (None when none is left out)."""
    if set(LEARNED) <= set(defaults):
        return None
    if importlib.util.find_spec("torch") is None:
        return "the learned baselines are left out: torch (the [train] extra) is not installed"
    return "a learned baseline is left out: its shipped checkpoints are missing"


#: Why the learned baselines are not among the defaults (None when they are): said wherever the default is used.
LEARNED_LEFT_OUT = left_out(DEFAULT_POLICIES)


def die_with_parent(parent: int) -> None:
    """In a worker process: exit when process ``parent`` dies (even by SIGKILL), so no worker is
    left running, adopted by init. Linux's ``prctl(PR_SET_PDEATHSIG)`` asks the kernel for a
    SIGTERM; elsewhere (and as a guard) a thread checks the parent every half second."""
    if sys.platform.startswith("linux"):
        try:
            libc = ctypes.CDLL(None, use_errno=True)
            libc.prctl(PR_SET_PDEATHSIG, signal.SIGTERM, 0, 0, 0)
        except (OSError, AttributeError):
            pass
    if os.getppid() != parent:  # it died before the request took effect
        os._exit(1)

    def watch() -> None:
        while True:
            time.sleep(0.5)
            if os.getppid() != parent:
                os._exit(1)

    threading.Thread(target=watch, name="parent-watchdog", daemon=True).start()


#: ``prctl`` option: the signal a process gets when its parent dies.
PR_SET_PDEATHSIG = 1


#: How ``evaluate`` runs episodes.
EXECUTORS = ("processes", "ray")


def check_executor(executor: str, ray_address: str | None) -> None:
    """``ValueError`` for an unknown executor, a Ray address without Ray, or Ray not installed."""
    check_choice("executor", executor, EXECUTORS)
    if ray_address is not None and executor != "ray":
        raise ValueError(f"ray_address={ray_address!r} needs executor='ray' (got executor={executor!r})")
    if executor == "ray":
        try:
            import ray  # noqa: F401
        except ImportError:
            raise ValueError("executor='ray' needs Ray: pip install 'cellular-ants-env[ray]'") from None


def _run_job(job: tuple[str, str, int, str, str | None, str | None, str]) -> dict[str, Any]:
    return run_episode(*job)


def evaluate(
    policy: str,
    scenarios: Sequence[str],
    seeds: Iterable[int] = (0,),
    backend: str = "grid",
    workers: int = 1,
    *,
    suite: str | None = None,
    checkpoint: str | None = None,
    progress: bool = False,
    episodes: Sequence[tuple[str, int]] | None = None,
    on_record: Callable[[dict[str, Any]], None] | None = None,
    protocol: str = PROTOCOL_VERSION,
    executor: str = "processes",
    ray_address: str | None = None,
) -> list[dict[str, Any]]:
    """Per-episode records of ``policy`` on every (scenario, seed) pair.

    Args:
        policy: a name of ``POLICIES`` or ``"package.module:factory"``.
        scenarios: scenario names; the episodes are every (scenario, seed) pair (ignored when
            ``episodes`` is given).
        seeds: the seeds of those pairs.
        backend: ``"grid"`` or ``"physics"``.
        workers: worker processes (1 runs in this process).
        suite: suite name stored in the records.
        checkpoint: checkpoint hash stored in the records.
        progress: draw a progress bar on stderr.
        episodes: explicit ``(scenario, seed)`` pairs.
        on_record: called with each record as it completes, in order (e.g. to append it to a log).
        protocol: the protocol version stored in the records.
        executor: ``"processes"`` (a local pool of ``workers`` processes) or ``"ray"`` (``workers``
            Ray actors; see ``evaluation.distributed``): the records are the same either way.
        ray_address: with ``"ray"``: ``None`` starts a local Ray instance, ``"auto"`` or a Ray
            address joins a running cluster.
    """
    check_choice("backend", backend, BACKEND_NAMES)
    workers = check_int("workers", workers, minimum=1)
    policy_factory(policy)  # fail early on a bad name
    pairs = list(episodes) if episodes is not None else list(product(scenarios, seeds))
    check_choice("protocol version", protocol, PROTOCOL_VERSIONS)
    check_executor(executor, ray_address)
    jobs = [(policy, scenario, int(seed), backend, suite, checkpoint, protocol) for scenario, seed in pairs]
    label = f"{policy}" + (f" / {suite}" if suite else "")
    bar = tqdm(total=len(jobs), desc=label, unit="episode", file=sys.stderr, dynamic_ncols=True) if progress else None
    records: list[dict[str, Any]] = []

    def take(record: dict[str, Any]) -> None:
        records.append(record)
        if on_record is not None:
            on_record(record)
        if bar is not None:
            bar.update()

    if executor == "ray" and jobs:
        from cellular_ants_env.evaluation.distributed import ray_records

        for record in ray_records(jobs, workers, ray_address):
            take(record)
    elif workers == 1 or len(jobs) <= 1:
        for job in jobs:
            take(_run_job(job))
    else:
        with ProcessPoolExecutor(max_workers=workers, initializer=die_with_parent, initargs=(os.getpid(),)) as pool:
            for record in pool.map(_run_job, jobs, chunksize=max(1, len(jobs) // (8 * workers))):
                take(record)
    if bar is not None:
        bar.close()
    return records
