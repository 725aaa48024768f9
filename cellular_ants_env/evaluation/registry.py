"""The policies known by name: the one registry the CLI, the demo and evaluation read.

A name maps to a factory ``factory(env, seed=...)`` returning a policy of the project's
protocol: ``random``, ``greedy``, ``ca_rules`` (the extended rules), ``ca_rules_paper`` (the
chapter's rules alone, ``CARulePolicy(rules="paper")``), ``pibt`` (decentralised), the
centralised ``planner`` (it reads the env's state, not observations: ``CENTRALISED``) and the
shipped learned baselines with their
members (:mod:`cellular_ants_env.training.shipped`). The learned ones need torch (the
``[train]`` extra), imported only when one is built.
"""

from __future__ import annotations

from collections.abc import Callable
from functools import partial
from pathlib import Path
from typing import Any, Final

from cellular_ants_env.planners import PIBTPolicy, PlannerPolicy
from cellular_ants_env.policies.base import BasePolicy, GreedyPolicy, RandomPolicy
from cellular_ants_env.policies.ca_rules import CARulePolicy
from cellular_ants_env.training.shipped import LEARNED, SEED_SEPARATOR, members, row_name, shipped_checkpoint


def _learned(path: Path, env: Any, seed: int | None = None) -> BasePolicy:
    """A shipped checkpoint as a policy (needs the ``[train]`` extra)."""
    from cellular_ants_env.training.policy import load_policy

    return load_policy(env, path, seed=seed)


def _registry() -> dict[str, Callable[..., BasePolicy]]:
    table: dict[str, Callable[..., BasePolicy]] = {
        "random": RandomPolicy,
        "greedy": GreedyPolicy,
        "ca_rules": CARulePolicy,
        "ca_rules_paper": partial(CARulePolicy, rules="paper"),  # the chapter's rules alone
        "pibt": PIBTPolicy,
        "planner": PlannerPolicy,
    }
    for name, seeds in LEARNED.items():
        table[name] = partial(_learned, shipped_checkpoint(name, seeds[0]))
        for seed, member in zip(seeds, members(name), strict=True):
            table[member] = partial(_learned, shipped_checkpoint(name, seed))
    return table


POLICIES: Final[dict[str, Callable[..., BasePolicy]]] = _registry()
#: The revision of a scripted policy whose episodes changed since the first logged ones (the
#: package version that changed them). It is part of every record's key (``revision``), so the
#: leaderboard plays a revised policy's episodes again instead of reusing the old records. A
#: policy not named here is at its first revision (``None``, as in records written before the
#: field existed); a learned one is known by its checkpoint's hash instead. Change the episodes
#: a policy plays and its entry here must change too: ``tests/evaluation/test_revisions.py``
#: fails otherwise.
REVISIONS: Final[dict[str, str]] = {"ca_rules": "0.13"}
#: Policies that read the env's whole state rather than each robot's observation.
CENTRALISED: Final[frozenset[str]] = frozenset({"planner"})


def revision(policy: str) -> str | None:
    """The revision of ``policy`` (a spec) in the records: ``REVISIONS``' entry, else ``None``."""
    return REVISIONS.get(policy)


def policy_names() -> str:
    """The names for help texts: ``ppo[/seed0-2]`` stands for a learned name and its members."""
    out = []
    for name in POLICIES:
        if row_name(name) is not None:
            continue
        seeds = LEARNED.get(name)
        out.append(f"{name}[{SEED_SEPARATOR}{seeds[0]}-{seeds[-1]}]" if seeds else name)
    return ", ".join(out)
