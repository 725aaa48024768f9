"""The learned baselines shipped with the package: one checkpoint per training seed
(``training/checkpoints/<name>_seed<k>.zip``); ``"ppo/seed1"`` names one member, ``"ppo"`` the
baseline (its first seed's checkpoint when one policy is built; all its seeds on the leaderboard).
"""

from __future__ import annotations

from pathlib import Path
from typing import Final

#: Where the shipped checkpoints are.
CHECKPOINTS: Final = Path(__file__).resolve().parent / "checkpoints"
#: The learned baselines: name -> training seeds shipped (``baselines/train_ppo.py --algo``;
#: ``imitation``, ``imitation_gru``: ``baselines/train_imitation.py`` with an MLP or a GRU, the round
#: chosen on validation maps; ``mappo``: ``baselines/train_mappo.py``, the final actor).
LEARNED: Final[dict[str, tuple[int, ...]]] = {
    "ppo": (0, 1, 2),
    "maskable_ppo": (0, 1, 2),
    "imitation": (0, 1, 2),
    "imitation_gru": (0, 1, 2),
    "mappo": (0, 1, 2),
}
#: What separates a learned name from its seed in a member's name (``"ppo/seed1"``).
SEED_SEPARATOR: Final = "/seed"


def shipped_checkpoint(name: str, seed: int) -> Path:
    """The shipped checkpoint file of learned baseline ``name`` trained with ``seed``."""
    return CHECKPOINTS / f"{name}_seed{seed}.zip"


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


def member_checkpoint(member: str) -> Path:
    """The shipped checkpoint of a member name (``"ppo/seed1"``)."""
    name = row_name(member)
    if name is None:
        raise ValueError(f"{member!r} is not a learned baseline's member; allowed: {', '.join(_all_members())}")
    return shipped_checkpoint(name, int(member.partition(SEED_SEPARATOR)[2]))


def _all_members() -> list[str]:
    return [m for name in LEARNED for m in members(name)]
