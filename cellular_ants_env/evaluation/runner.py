"""``evaluate``: run a policy on episodes, in parallel worker processes, to per-episode records.

An episode is a pure function of (policy, scenario, seed): records are identical whatever the
number of workers, and come back in the order of the episodes asked for.
"""

from __future__ import annotations

import ctypes
import hashlib
import importlib
import os
import platform
import signal
import subprocess
import sys
import threading
import time
from collections.abc import Callable, Iterable, Sequence
from concurrent.futures import ProcessPoolExecutor
from functools import lru_cache
from itertools import product
from pathlib import Path
from typing import Any

from tqdm import tqdm

from cellular_ants_env.backends import BACKEND_NAMES
from cellular_ants_env.errors import check_choice, check_int
from cellular_ants_env.evaluation.protocol import METRICS, ON_ARRIVAL, PROTOCOL_VERSION, PROTOCOL_VERSIONS
from cellular_ants_env.policies.base import BasePolicy
from cellular_ants_env.policies.registry import LEARNED, POLICIES, shipped_checkpoint


def _default_policies() -> tuple[str, ...]:
    """random, greedy, the CA rules, and each learned baseline whose shipped checkpoints are all
    there, when torch (the ``[train]`` extra) is installed."""
    import importlib.util

    base = ("random", "greedy", "ca_rules")
    if importlib.util.find_spec("torch") is None:
        return base
    learned = [
        name for name, seeds in LEARNED.items() if all(shipped_checkpoint(name, seed).is_file() for seed in seeds)
    ]
    return (*base, *learned)


#: The policies the leaderboard ranks by default.
DEFAULT_POLICIES = _default_policies()


#: A policy spec ``"checkpoint:PATH"`` loads a learned checkpoint through the safe loader.
CHECKPOINT_PREFIX = "checkpoint:"


def policy_factory(spec: str) -> Callable[..., BasePolicy]:
    """The factory a policy spec names: a name of ``POLICIES``, ``"checkpoint:PATH"`` (an SB3
    checkpoint, loaded without running code from it) or ``"package.module:factory"``
    (``factory(env, seed=...)`` returns a policy of the project's protocol)."""
    if spec in POLICIES:
        return POLICIES[spec]
    if spec.startswith(CHECKPOINT_PREFIX):
        return checkpoint_factory(spec[len(CHECKPOINT_PREFIX) :])
    module, sep, attr = spec.partition(":")
    if not sep:
        raise ValueError(
            f"unknown policy {spec!r}; allowed: {', '.join(POLICIES)}, 'checkpoint:PATH' or 'package.module:factory'"
        )
    try:
        factory = getattr(importlib.import_module(module), attr)
    except (ImportError, AttributeError) as err:
        raise ValueError(f"policy {spec!r} cannot be loaded: {err}") from None
    if not callable(factory):
        raise ValueError(f"policy {spec!r} is not callable")
    return factory


def checkpoint_factory(path: str | Path) -> Callable[..., BasePolicy]:
    """A factory of the policy in checkpoint ``path``, checked now (it loads, it fits the env's
    observation layout and actions); each worker loads it again, safely."""
    from cellular_ants_env.layout import ObservationLayout
    from cellular_ants_env.training.checkpoint import read_policy

    read_policy(path).check_fits(ObservationLayout(1, 1, 1, 1))  # the layout's fields do not depend on sizes

    def make(env: Any, seed: int | None = None) -> BasePolicy:
        from cellular_ants_env.training.policy import PPOPolicy

        return PPOPolicy(env, seed=seed, path=path)

    return make


def file_hash(path: str | Path) -> str:
    """SHA-256 of a checkpoint file (its identity in the records); of an RLlib checkpoint
    directory, of the files the loader reads (our JSON and every ``module_state.msgpack``)."""
    digest = hashlib.sha256()
    path = Path(path)
    files = [path]
    if path.is_dir():
        files = sorted(
            p for p in path.rglob("*") if p.is_file() and p.name in ("cellular_ants.json", "module_state.msgpack")
        )
    for file in files:
        digest.update(str(file.relative_to(path) if file != path else "").encode())
        with open(file, "rb") as handle:
            for block in iter(lambda: handle.read(1 << 20), b""):
                digest.update(block)
    return digest.hexdigest()


@lru_cache(maxsize=1)
def provenance() -> dict[str, Any]:
    """Package and library versions and the git commit (None outside a checkout)."""
    import gymnasium
    import numpy
    import pettingzoo

    import cellular_ants_env

    try:
        commit = subprocess.run(
            ["git", "rev-parse", "HEAD"],
            capture_output=True,
            text=True,
            check=True,
            timeout=5,
            cwd=Path(__file__).resolve().parent,
        ).stdout.strip()
    except (OSError, subprocess.SubprocessError):
        commit = None
    return {
        "versions": {
            "cellular_ants_env": cellular_ants_env.__version__,
            "numpy": numpy.__version__,
            "pettingzoo": pettingzoo.__version__,
            "gymnasium": gymnasium.__version__,
            "python": platform.python_version(),
        },
        "commit": commit,
    }


def run_episode(
    policy: str,
    scenario: str,
    seed: int,
    backend: str = "grid",
    suite: str | None = None,
    checkpoint: str | None = None,
    protocol: str = PROTOCOL_VERSION,
) -> dict[str, Any]:
    """One episode as a record (see the module docstring of ``cellular_ants_env.evaluation``)."""
    import cellular_ants_env
    from cellular_ants_env.rollout import rollout

    env = cellular_ants_env.parallel_env(scenario, backend=backend, on_arrival=ON_ARRIVAL)
    record = rollout(env, policy_factory(policy)(env, seed=seed), seed)
    s = env.scenario
    metrics = dict(record.metrics)
    metrics["makespan_ratio"] = metrics["makespan"] / max(metrics["makespan_lower_bound"], 1)
    metrics["communications"] = sum(g.communications for g in record.groups)
    missing = set(METRICS) - set(metrics)
    if missing:  # the protocol's metrics are a contract of the records
        raise RuntimeError(f"episode metrics lack {sorted(missing)}")
    return {
        "protocol": protocol,
        "policy": policy,
        "checkpoint": checkpoint,
        "suite": suite,
        "scenario": scenario,
        "seed": seed,
        "backend": backend,
        "params": {
            "height": s.height,
            "width": s.width,
            "n_robots": s.n_robots,
            "n_groups": s.n_groups,
            "levels": s.levels,
            "evaporation_period": s.evaporation_period,
            "release_interval": s.release_interval,
            "max_steps": s.max_steps,
        },
        "metrics": metrics,
        "groups": [
            {
                "arrival_steps": g.arrival_steps,
                "communications": g.communications,
                "arrived_together": g.arrived_together,
            }
            for g in record.groups
        ],
        **provenance(),
    }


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
        scenarios, seeds: the episodes are their product (ignored when ``episodes`` is given).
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
