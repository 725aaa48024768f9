"""The evaluation protocol, versioned, as data: suites, seeds, episode counts and metrics.

A *suite* is a list of ``(scenario, seed)`` episodes. The seed seeds both the env's reset and
the policy, so an episode is a pure function of (policy, scenario, seed). Procedural maps are
named by their held-out seed (``"rects/1000000"``) and played with seed 0.

Protocol ``1`` (grid backend):

| suite | episodes |
|---|---|
| ``paper`` | ``paper_rect``, ``paper_ellipse``, ``paper_dynamic``, seeds 0..19 (60) |
| ``rects``, ``ellipses``, ``mixed``, ``moving`` | the first 100 held-out maps of the family |

The physics scenarios join the protocol with the physics backend (a new version). ``quick``
keeps 3 seeds per paper scenario and 10 maps per family.
"""

from __future__ import annotations

from dataclasses import dataclass

from cellular_ants_env.errors import check_choice
from cellular_ants_env.scenarios import FAMILIES, PRESETS

PROTOCOL_VERSION = "1"

#: Metrics every record carries (the env's episode metrics plus the policy's communications).
METRICS: tuple[str, ...] = (
    "success",
    "success_rate",
    "makespan",
    "makespan_ratio",
    "collisions",
    "path_efficiency",
    "formation_error",
    "communications",
    "swaps",
)
#: Metrics for which lower is better (the others: higher is better).
LOWER_IS_BETTER = frozenset({"makespan", "makespan_ratio", "collisions", "formation_error", "communications"})
#: Metrics shown in the leaderboard tables.
HEADLINE: tuple[str, ...] = ("success", "makespan_ratio", "collisions", "path_efficiency", "formation_error")


@dataclass(frozen=True)
class Suite:
    """A named list of ``(scenario, seed)`` episodes."""

    name: str
    episodes: tuple[tuple[str, int], ...]


def suites(quick: bool = False) -> tuple[Suite, ...]:
    """The suites of protocol ``PROTOCOL_VERSION`` (``quick``: a short version)."""
    seeds, maps = (3, 10) if quick else (20, 100)
    paper = Suite("paper", tuple((name, seed) for name in PRESETS for seed in range(seeds)))
    families = tuple(
        Suite(name, tuple((f"{name}/{seed}", 0) for seed in family.heldout_seeds[:maps]))
        for name, family in FAMILIES.items()
    )
    return (paper, *families)


def suite_names() -> tuple[str, ...]:
    return tuple(s.name for s in suites(quick=True))


def get_suite(name: str, quick: bool = False) -> Suite:
    """The suite called ``name``."""
    check_choice("suite", name, suite_names())
    return next(s for s in suites(quick) if s.name == name)
