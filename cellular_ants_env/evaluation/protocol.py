"""The evaluation protocol, versioned, as data: suites, seeds, episode counts and metrics.

A *suite* is a list of ``(scenario, seed)`` episodes. The seed seeds both the env's reset and
the policy, so an episode is a pure function of (policy, scenario, seed). Procedural maps are
named by their held-out seed (``"rects/1000000"``) and played with seed 0.

Protocol ``3`` (the current one) is protocol 2 plus a suite per harder family and one on bodies:

| suite | backend | episodes |
|---|---|---|
| protocol 2's suites | | as below |
| ``traps``, ``corridors``, ``mazes``, ``dense``, ``large``, ``teams`` | grid | the family's first 100 held-out maps |
| ``hard_physics`` | physics | the first 4 held-out maps of each of ``HARD_PHYSICS_FAMILIES`` (20) |

(``large`` maps are not in ``hard_physics``: up to 96 x 96 cells of 78 mm, a 7.5 m arena, they
would take most of the protocol's time on bodies.)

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

``quick`` keeps 3 seeds per paper scenario, 10 maps per family, 2 seeds per Webots scenario,
1 per paper scenario on the physics backend and 1 map per family in ``hard_physics``. Version
history: ``1``, the grid suites only (the ``paper`` suite then drew every preset, which were the
three ``paper_*`` ones); ``2``, the physics suites added. Every version stays reproducible by
number: ``suites(version="2")``.
"""

from __future__ import annotations

from dataclasses import dataclass

from cellular_ants_env.errors import check_choice
from cellular_ants_env.scenarios.procedural import FAMILIES, HARD_FAMILIES, PAPER_FAMILIES

PROTOCOL_VERSION = "3"
PROTOCOL_VERSIONS = ("1", "2", "3")
#: Families of the ``hard_physics`` suite (protocol 3).
HARD_PHYSICS_FAMILIES = ("traps", "corridors", "mazes", "dense", "teams")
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


def _maps(family: str, count: int) -> tuple[tuple[str, int], ...]:
    return tuple((f"{family}/{seed}", 0) for seed in FAMILIES[family].heldout_seeds[:count])


def suites(quick: bool = False, version: str = PROTOCOL_VERSION) -> tuple[Suite, ...]:
    """The suites of protocol ``version`` (default the current one; ``quick``: a short version)."""
    check_choice("protocol version", version, PROTOCOL_VERSIONS)
    seeds, maps, webots, paper_physics, hard = (3, 10, 2, 1, 1) if quick else (20, 100, 10, 5, 4)
    paper = Suite("paper", tuple((name, seed) for name in PAPER_PRESETS for seed in range(seeds)))
    families = tuple(Suite(name, _maps(name, maps)) for name in PAPER_FAMILIES)
    if version == "1":
        return (paper, *families)
    physics = (
        Suite("webots", tuple((n, s) for n in WEBOTS_PRESETS for s in range(webots)), "physics"),
        Suite("paper_physics", tuple((n, s) for n in PAPER_PRESETS for s in range(paper_physics)), "physics"),
    )
    if version == "2":
        return (paper, *families, *physics)
    harder = tuple(Suite(name, _maps(name, maps)) for name in HARD_FAMILIES)
    hard_physics = Suite("hard_physics", sum((_maps(f, hard) for f in HARD_PHYSICS_FAMILIES), ()), "physics")
    return (paper, *families, *harder, *physics, hard_physics)


def suite_names(version: str = PROTOCOL_VERSION) -> tuple[str, ...]:
    return tuple(s.name for s in suites(quick=True, version=version))


def get_suite(name: str, quick: bool = False, version: str = PROTOCOL_VERSION) -> Suite:
    """The suite called ``name`` (of protocol ``version``)."""
    check_choice("suite", name, suite_names(version))
    return next(s for s in suites(quick, version) if s.name == name)
