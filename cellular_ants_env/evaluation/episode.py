"""One episode as a record: the policy specs, the record's provenance and :func:`run_episode`.

Both executors of :func:`~cellular_ants_env.evaluation.runner.evaluate` (worker processes and
Ray actors, :mod:`cellular_ants_env.evaluation.distributed`) run episodes through this module.
"""

from __future__ import annotations

import hashlib
import importlib
import inspect
import platform
import subprocess
from collections.abc import Callable
from functools import lru_cache
from pathlib import Path
from typing import Any

from cellular_ants_env.evaluation.log import record_key
from cellular_ants_env.evaluation.protocol import ON_ARRIVAL, PROTOCOL_VERSION, metrics_of
from cellular_ants_env.evaluation.registry import POLICIES, revision
from cellular_ants_env.policies.base import BasePolicy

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
    try:
        signature = inspect.signature(factory)
    except (TypeError, ValueError):  # some callables have none to read: they are tried as they are
        return factory
    try:
        signature.bind(None, seed=0)
    except TypeError:
        raise ValueError(
            f"policy {spec!r} must be a factory called as factory(env, seed=...) returning a policy; "
            f"its signature is {signature}"
        ) from None
    return factory


def checkpoint_factory(path: str | Path) -> Callable[..., BasePolicy]:
    """A factory of the policy in checkpoint ``path``, checked now (it loads, it fits the env's
    observation layout and actions); each worker loads it again, safely."""
    from cellular_ants_env.layout import ObservationLayout
    from cellular_ants_env.training.checkpoint import read_policy

    read_policy(path).check_fits(ObservationLayout(1, 1, 1, 1))  # the layout's fields do not depend on sizes

    def make(env: Any, seed: int | None = None) -> BasePolicy:
        from cellular_ants_env.training.policy import load_policy

        return load_policy(env, path, seed=seed)

    return make


def file_hash(path: str | Path) -> str:
    """SHA-256 of a checkpoint file (its identity in the records); of an RLlib checkpoint
    directory, of the files the loader reads (our JSON and every ``module_state.msgpack``).
    Anything else (a device, a pipe) is a ``ValueError``: it could be read for ever."""
    digest = hashlib.sha256()
    path = Path(path)
    if not (path.is_dir() or path.is_file()):
        raise ValueError(f"checkpoint {str(path)!r} is not a regular file or a checkpoint directory")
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


def episode_key(
    protocol: str, policy: str, checkpoint: str | None, suite: str | None, scenario: str, seed: int, backend: str
) -> tuple[Any, ...]:
    """The log key (``log.KEY_FIELDS``) of the record ``run_episode`` writes for this episode:
    the revision is the policy's current one, so an earlier revision's record does not match."""
    fields = {"protocol": protocol, "policy": policy, "checkpoint": checkpoint, "suite": suite}
    return record_key({**fields, "scenario": scenario, "seed": seed, "backend": backend, "revision": revision(policy)})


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
    groups: list[dict[str, Any]] = [
        {"arrival_steps": g.arrival_steps, "communications": g.communications, "arrived_together": g.arrived_together}
        for g in record.groups
    ]
    if protocol >= "4":
        costs = [
            group_costs(g.arrival_steps, k * s.release_interval, metrics["steps"]) for k, g in enumerate(record.groups)
        ]
        for group, (makespan, cost), bound in zip(groups, costs, s.group_makespan_bounds):
            group.update(makespan=makespan, sum_of_costs=cost, bound=bound)
        metrics["makespan_bound"] = s.makespan_bound
        metrics["makespan_over_bound"] = metrics["makespan"] / max(s.makespan_bound, 1)
        metrics["sum_of_costs"] = sum(cost for _, cost in costs)
    missing = set(metrics_of(protocol)) - set(metrics)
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
        "revision": revision(policy),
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
        "groups": groups,
        **provenance(),
    }


def group_costs(arrival_steps: list[int], release: int, steps: int) -> tuple[int, int]:
    """A subgroup's makespan (its last arrival step; ``steps``, the episode's length, when a robot
    is not home) and sum of costs (over its robots, steps from the release to the arrival, or to
    the episode's end for a robot not home)."""
    done = [step if step >= 0 else steps for step in arrival_steps]
    return max(done), sum(step - release for step in done)
