"""The evaluation protocol, versioned, as data: suites, seeds, episode counts and metrics.

A *suite* is a list of ``(scenario, seed)`` episodes. The seed seeds both the env's reset and
the policy, so an episode is a pure function of (policy, scenario, seed). Procedural maps are
named by their held-out seed (``"rects/1000000"``) and played with seed 0.

Protocol ``2``:

| suite | backend | episodes |
|---|---|---|
| ``paper`` | grid | ``paper_rect``, ``paper_ellipse``, ``paper_dynamic``, seeds 0..19 (60) |
| ``rects``, ``ellipses``, ``mixed``, ``moving`` | grid | the first 100 held-out maps of the family |
| ``webots`` | physics | ``webots_rect``, ``webots_circle``, ``webots_dynamic``, seeds 0..9 (30) |
| ``paper_physics`` | physics | the three ``paper_*`` presets, seeds 0..4 (15) |

Episodes run with ``on_arrival="leave"``: a policy is shown the robots still on their way, as in
protocols 1 and 2 (``ON_ARRIVAL``), so a policy that draws random numbers per observation draws
the same stream whatever the env's default.

``quick`` keeps 3 seeds per paper scenario, 10 maps per family, 2 seeds per Webots scenario
and 1 per paper scenario on the physics backend. Version history: ``1``, the grid suites only
(the ``paper`` suite then drew every preset, which were the three ``paper_*`` ones).
"""

from __future__ import annotations

from dataclasses import dataclass

from cellular_ants_env.errors import check_choice
from cellular_ants_env.scenarios import FAMILIES

PROTOCOL_VERSION = "2"
#: The env's ``on_arrival`` in every episode of the protocol.
ON_ARRIVAL = "leave"
PAPER_PRESETS = ("paper_rect", "paper_ellipse", "paper_dynamic")
WEBOTS_PRESETS = ("webots_rect", "webots_circle", "webots_dynamic")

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
    backend: str = "grid"


def suites(quick: bool = False) -> tuple[Suite, ...]:
    """The suites of protocol ``PROTOCOL_VERSION`` (``quick``: a short version)."""
    seeds, maps, webots, paper_physics = (3, 10, 2, 1) if quick else (20, 100, 10, 5)
    paper = Suite("paper", tuple((name, seed) for name in PAPER_PRESETS for seed in range(seeds)))
    families = tuple(
        Suite(name, tuple((f"{name}/{seed}", 0) for seed in family.heldout_seeds[:maps]))
        for name, family in FAMILIES.items()
    )
    physics = (
        Suite("webots", tuple((n, s) for n in WEBOTS_PRESETS for s in range(webots)), "physics"),
        Suite("paper_physics", tuple((n, s) for n in PAPER_PRESETS for s in range(paper_physics)), "physics"),
    )
    return (paper, *families, *physics)


def suite_names() -> tuple[str, ...]:
    return tuple(s.name for s in suites(quick=True))


def get_suite(name: str, quick: bool = False) -> Suite:
    """The suite called ``name``."""
    check_choice("suite", name, suite_names())
    return next(s for s in suites(quick) if s.name == name)
