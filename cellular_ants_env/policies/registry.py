"""The policies known by name: the one registry the CLI, the demo and evaluation read.

A name maps to a factory ``factory(env, seed=...)`` returning a policy of the project's
protocol. The learned baselines are shipped as one checkpoint per training seed
(``training/checkpoints/<name>_seed<k>.zip``): ``"ppo/seed1"`` names one of them, ``"ppo"`` the
first seed's; the leaderboard ranks a learned name over all its seeds (``members``). They need
torch (the ``[train]`` extra), imported only when one is built.
"""

from __future__ import annotations

from collections.abc import Callable
from functools import partial
from pathlib import Path
from typing import Any, Final

from cellular_ants_env.policies.base import BasePolicy, GreedyPolicy, RandomPolicy
from cellular_ants_env.policies.ca_rules import CARulePolicy

#: Where the shipped checkpoints are.
CHECKPOINTS: Final = Path(__file__).resolve().parent.parent / "training" / "checkpoints"
#: The learned baselines: name -> training seeds shipped (``baselines/train_ppo.py --algo``).
LEARNED: Final[dict[str, tuple[int, ...]]] = {"ppo": (0, 1, 2), "maskable_ppo": (0, 1, 2)}
#: What separates a learned name from its seed in a member's name (``"ppo/seed1"``).
SEED_SEPARATOR: Final = "/seed"


def shipped_checkpoint(name: str, seed: int) -> Path:
    """The shipped checkpoint file of learned baseline ``name`` trained with ``seed``."""
    return CHECKPOINTS / f"{name}_seed{seed}.zip"


def _learned(path: Path, env: Any, seed: int | None = None) -> BasePolicy:
    """A shipped checkpoint as a policy (needs the ``[train]`` extra)."""
    from cellular_ants_env.training.policy import PPOPolicy

    return PPOPolicy(env, seed=seed, path=path)


def members(name: str) -> tuple[str, ...]:
    """The member names of a learned baseline (one per shipped seed), else ``(name,)``."""
    if name not in LEARNED:
        return (name,)
    return tuple(f"{name}{SEED_SEPARATOR}{seed}" for seed in LEARNED[name])


def row_name(policy: str) -> str | None:
    """The learned baseline a member name belongs to (``"ppo/seed1"`` -> ``"ppo"``), else None."""
    name, sep, seed = policy.partition(SEED_SEPARATOR)
    if sep and name in LEARNED and seed.isdigit() and int(seed) in LEARNED[name]:
        return name
    return None


def _registry() -> dict[str, Callable[..., BasePolicy]]:
    table: dict[str, Callable[..., BasePolicy]] = {
        "random": RandomPolicy,
        "greedy": GreedyPolicy,
        "ca_rules": CARulePolicy,
    }
    for name, seeds in LEARNED.items():
        table[name] = partial(_learned, shipped_checkpoint(name, seeds[0]))
        for seed, member in zip(seeds, members(name), strict=True):
            table[member] = partial(_learned, shipped_checkpoint(name, seed))
    return table


POLICIES: Final[dict[str, Callable[..., BasePolicy]]] = _registry()


def member_checkpoint(member: str) -> Path:
    """The shipped checkpoint of a member name (``"ppo/seed1"``)."""
    name = row_name(member)
    if name is None:
        raise ValueError(f"{member!r} is not a learned baseline's member; allowed: {', '.join(_all_members())}")
    return shipped_checkpoint(name, int(member.partition(SEED_SEPARATOR)[2]))


def _all_members() -> list[str]:
    return [m for name in LEARNED for m in members(name)]


def policy_names() -> str:
    """The names for help texts: ``ppo[/seed0-2]`` stands for a learned name and its members."""
    out = []
    for name in POLICIES:
        if row_name(name) is not None:
            continue
        seeds = LEARNED.get(name)
        out.append(f"{name}[{SEED_SEPARATOR}{seeds[0]}-{seeds[-1]}]" if seeds else name)
    return ", ".join(out)
