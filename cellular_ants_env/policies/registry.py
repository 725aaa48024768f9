"""The policies known by name: the one registry the CLI, the demo and evaluation read.

A name maps to a factory ``factory(env, seed=...)`` returning a policy of the project's
protocol. ``"ppo"`` loads the shipped checkpoint and needs the ``[train]`` extra (its module
is imported only when it is built).
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any, Final

from cellular_ants_env.policies.base import BasePolicy, GreedyPolicy, RandomPolicy
from cellular_ants_env.policies.ca_rules import CARulePolicy


def _ppo(env: Any, seed: int | None = None) -> BasePolicy:
    """The shipped PPO checkpoint (needs the ``[train]`` extra)."""
    from cellular_ants_env.training.policy import ppo_policy

    return ppo_policy(env, seed=seed)


POLICIES: Final[dict[str, Callable[..., BasePolicy]]] = {
    "random": RandomPolicy,
    "greedy": GreedyPolicy,
    "ca_rules": CARulePolicy,
    "ppo": _ppo,
}
