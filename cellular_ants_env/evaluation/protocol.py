"""The evaluation protocol, versioned, as data: suites, seeds, episode counts and metrics.

A *suite* is a list of ``(scenario, seed)`` episodes. The seed seeds both the env's reset and
the policy, so an episode is a pure function of (policy, scenario, seed). Procedural maps are
named by their held-out seed (``"rects/1000000"``) and played with seed 0.

Protocol ``4`` (the current one) is protocol 3 plus a suite per kind of map it adds, an
out-of-distribution block, and those kinds on bodies; it ranks the planners beside the CA rules:

| suite | backend | episodes |
|---|---|---|
| protocol 3's suites | | as below |
| each of ``KIND_FAMILIES`` (``rooms``, ``caves``, ``combs``, ...) | grid | its first 100 held-out maps |
| each of ``OOD_FAMILIES`` (``labyrinths``, ``diagonals``; ``ood``) | grid | its first 100 held-out maps |
| ``hard_physics`` | physics | protocol 3's 20, plus the first 2 held-out maps of each of ``KIND_FAMILIES`` (38) |

Its records add ``makespan_bound`` (``Scenario.makespan_bound``: a lower bound whatever slots
swap), ``makespan_over_bound`` and ``sum_of_costs`` (over robots, the steps from its release to
its arrival, or to the episode's end for a robot not home), and per subgroup its ``makespan``
(its last arrival, or the episode's steps), ``sum_of_costs`` and ``bound``; its tables compare
every policy with the centralised ``planner`` on the same episodes (``REFERENCE_PLANNER``).
Every shipped learned baseline was trained before protocol 4's kinds existed, so all ten kinds
are out of distribution for them; ``ood`` marks the two that stay so for any policy.

Protocol ``3`` is protocol 2 plus a suite per harder family and one on bodies:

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

``quick`` keeps 3 seeds per paper scenario, 10 maps per family or kind, 2 seeds per Webots scenario,
1 per paper scenario on the physics backend and 1 map per family in ``hard_physics``. Version
history: ``1``, the grid suites only (the ``paper`` suite then drew every preset, which were the
three ``paper_*`` ones); ``2``, the physics suites added. Every version stays reproducible by
number: ``suites(version="2")``.
"""

from __future__ import annotations

from dataclasses import dataclass

from cellular_ants_env.errors import check_choice
from cellular_ants_env.scenarios.procedural import (
    FAMILIES,
    HARD_FAMILIES,
    KIND_FAMILIES,
    OOD_FAMILIES,
    PAPER_FAMILIES,
)

PROTOCOL_VERSION = "4"
PROTOCOL_VERSIONS = ("1", "2", "3", "4")
#: Families of the ``hard_physics`` suite (protocol 3).
HARD_PHYSICS_FAMILIES = ("traps", "corridors", "mazes", "dense", "teams")
#: The env's ``on_arrival`` in every episode of the protocol.
ON_ARRIVAL = "leave"
PAPER_PRESETS = ("paper_rect", "paper_ellipse", "paper_dynamic")
WEBOTS_PRESETS = ("webots_rect", "webots_circle", "webots_dynamic")

#: Metrics every record carries (the env's episode metrics plus the policy's communications);
#: protocol 4's records add ``METRICS_ADDED_IN_4``.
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
METRICS_ADDED_IN_4: tuple[str, ...] = ("makespan_bound", "makespan_over_bound", "sum_of_costs")
#: The policy every protocol-4 table compares with, episode by episode.
REFERENCE_PLANNER = "planner"
#: Metrics of a record over the planner's on the same episode (computed when tables are made).
VS_PLANNER: tuple[str, ...] = ("makespan_vs_planner", "sum_of_costs_vs_planner")
#: Metrics for which lower is better (the others: higher is better).
LOWER_IS_BETTER = frozenset(
    {
        "makespan",
        "makespan_ratio",
        "makespan_over_bound",
        "sum_of_costs",
        *VS_PLANNER,
        "collisions",
        "formation_error",
        "communications",
    }
)
#: Metrics shown in the leaderboard tables of protocols 1-3.
HEADLINE: tuple[str, ...] = ("success", "makespan_ratio", "collisions", "path_efficiency", "formation_error")
#: ... and of protocol 4 (``collisions`` are the refused moves).
HEADLINE_4: tuple[str, ...] = ("success", *VS_PLANNER, "makespan_over_bound", "collisions", "formation_error")


def metrics_of(version: str) -> tuple[str, ...]:
    """The metrics every record of protocol ``version`` carries."""
    return METRICS + METRICS_ADDED_IN_4 if version >= "4" else METRICS


def headline_of(version: str) -> tuple[str, ...]:
    """The metrics of protocol ``version``'s tables."""
    return HEADLINE_4 if version >= "4" else HEADLINE


@dataclass(frozen=True)
class Suite:
    """A named list of ``(scenario, seed)`` episodes."""

    name: str
    episodes: tuple[tuple[str, int], ...]
    backend: str = "grid"
    #: a kind of map no policy trains on (it has no training maps)
    ood: bool = False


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
    on_bodies = sum((_maps(f, hard) for f in HARD_PHYSICS_FAMILIES), ())
    if version == "3":
        return (paper, *families, *harder, *physics, Suite("hard_physics", on_bodies, "physics"))
    kinds = tuple(Suite(name, _maps(name, maps)) for name in KIND_FAMILIES)
    ood = tuple(Suite(name, _maps(name, maps), ood=True) for name in OOD_FAMILIES)
    kinds_on_bodies = sum((_maps(f, 1 if quick else 2) for f in KIND_FAMILIES), ())
    hard_physics = Suite("hard_physics", on_bodies + kinds_on_bodies, "physics")
    return (paper, *families, *harder, *kinds, *ood, *physics, hard_physics)


def suite_names(version: str = PROTOCOL_VERSION) -> tuple[str, ...]:
    return tuple(s.name for s in suites(quick=True, version=version))


def get_suite(name: str, quick: bool = False, version: str = PROTOCOL_VERSION) -> Suite:
    """The suite called ``name`` (of protocol ``version``)."""
    check_choice("suite", name, suite_names(version))
    return next(s for s in suites(quick, version) if s.name == name)
