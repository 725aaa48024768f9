"""The CA rules as data: readable tables compiled to vectorised lookups (numpy only).

Two tables drive :class:`~cellular_ants_env.policies.ca_rules.CARulePolicy`:

* ``DECISION_RULES``, the decision order of the paper's flowchart (Fig. 9.9): which rule
  family fires and what it does, from five yes/no facts a robot knows;
* ``SCAN_RULES``, the collision-avoidance rules (Table 9.1, Fig. 9.5): the move chosen from
  the states of the 8 Moore neighbours when a robot bypasses an obstacle.

The Moore ring is indexed clockwise from north: 0 N, 1 NE, 2 E, 3 SE, 4 S, 5 SW, 6 W, 7 NW
(ring index ``k`` is action ``k + 1``).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Final

import numpy as np
import numpy.typing as npt

from cellular_ants_env.errors import check_float, check_int
from cellular_ants_env.types import MOORE_OF_ACTION, MOVES

#: ``RING[k] = (d_row, d_col)`` of ring direction ``k``; ``RING_MOORE[k]`` its Moore-patch index.
RING: Final = MOVES[1:].copy()
RING_MOORE: Final = MOORE_OF_ACTION[1:].copy()
RING_NAMES: Final = ("N", "NE", "E", "SE", "S", "SW", "W", "NW")

# ---------------------------------------------------------------------------- decision order
#: Rule families, as reported per robot by the policy (``FAMILY_NAMES[code]``).
FAMILY_NAMES: Final = ("none", "avoidance", "pheromone", "formation")
NONE, AVOIDANCE, PHEROMONE, FORMATION = range(4)
#: What the firing rule does.
#: (``HOLD``: no rule moves the robot; not to be confused with the action ``types.STAY``.)
DECISION_NAMES: Final = ("hold", "follow_wall", "greedy_or_bypass", "aco", "wait", "greedy")
HOLD, FOLLOW_WALL, GREEDY_OR_BYPASS, ACO, WAIT, GREEDY = range(6)

#: Facts, in the order of the pattern strings below.
DECISION_FACTS: Final = ("bypassing", "obstacle_near", "pheromone_ahead", "near_nest", "neighbour_behind")

#: The flowchart as a table (first match wins; ``*`` matches either). An obstacle in the
#: neighbourhood (or a bypass under way) calls for avoidance; else pheromone ahead calls for
#: the ACO rule, except on the final approach to the nest (ours: there the subgroup
#: re-synchronises); else the robot talks to its neighbours and waits for one that is behind,
#: or moves on.
DECISION_RULES: Final[tuple[tuple[str, str, str], ...]] = (
    # facts  family       decision
    ("1****", "avoidance", "follow_wall"),
    ("01***", "avoidance", "greedy_or_bypass"),
    ("0010*", "pheromone", "aco"),
    ("00**1", "formation", "wait"),
    ("00**0", "formation", "greedy"),
)


def compile_decisions(
    rules: tuple[tuple[str, str, str], ...] = DECISION_RULES,
) -> tuple[npt.NDArray[np.int64], npt.NDArray[np.int64]]:
    """``(family, decision)`` lookup tables over the 32 fact patterns.

    The index of a pattern is ``sum(fact_i << i)`` with facts in ``DECISION_FACTS`` order.
    Raises ``ValueError`` if some pattern matches no rule.
    """
    n_facts = len(DECISION_FACTS)
    facts = (np.arange(2**n_facts)[:, None] >> np.arange(n_facts)) & 1  # (32, 5)
    family = np.full(2**n_facts, -1, dtype=np.int64)
    decision = np.full(2**n_facts, -1, dtype=np.int64)
    for pattern, fam, dec in rules:
        if len(pattern) != n_facts or set(pattern) - set("01*"):
            raise ValueError(f"decision rule pattern {pattern!r} must be {n_facts} of '0', '1', '*'")
        match = np.ones(2**n_facts, dtype=bool)
        for i, ch in enumerate(pattern):
            if ch != "*":
                match &= facts[:, i] == int(ch)
        fresh = match & (family < 0)
        family[fresh] = FAMILY_NAMES.index(fam)
        decision[fresh] = DECISION_NAMES.index(dec)
    if (family < 0).any():
        raise ValueError(f"decision rules leave fact patterns {np.flatnonzero(family < 0).tolist()} undecided")
    return family, decision


# ---------------------------------------------------------------------------- avoidance scan
#: The collision-avoidance rules in the robot's own frame: the scan starts at cell 0 (the
#: front: the robot's desired direction, or the wall when following one) and turns step by
#: step (45 degrees) toward the bypass side. ``o`` obstacle, ``f`` free, ``*`` either.
#: Rotated to all 8 start directions and mirrored for the two sides this covers every
#: neighbourhood (Table 9.1 lists 8 of these cases); e.g. a robot heading north that bypasses
#: to the right with NW and N obstacles and NE free moves NE (Fig. 9.5a).
SCAN_RULES: Final[tuple[tuple[str, int], ...]] = (
    # cells 0..7 from the front, turning to the bypass side -> cell to move to (-1: stay)
    ("f*******", 0),
    ("of******", 1),
    ("oof*****", 2),
    ("ooof****", 3),
    ("oooof***", 4),
    ("ooooof**", 5),
    ("oooooof*", 6),
    ("ooooooof", 7),
    ("oooooooo", -1),
)


def compile_scan(rules: tuple[tuple[str, int], ...] = SCAN_RULES) -> npt.NDArray[np.int64]:
    """``SCAN[pattern, start, side]``: ring direction to move to, or -1 to stay.

    ``pattern`` has bit ``k`` set when ring cell ``k`` is blocked; ``start`` is the ring index
    of relative cell 0; ``side`` 0 turns clockwise (ring index + 1 per step), 1
    counter-clockwise. Raises ``ValueError`` if some neighbourhood matches no rule.
    """
    blocked = (np.arange(256)[:, None] >> np.arange(8)) & 1  # (256, 8) in ring order
    table = np.full((256, 8, 2), -2, dtype=np.int64)
    for start in range(8):
        for side, turn in enumerate((1, -1)):
            ring_of_rel = (start + turn * np.arange(8)) % 8  # relative cell -> ring index
            rel = blocked[:, ring_of_rel]  # (256, 8) relative states
            for cells, move in rules:
                if len(cells) != 8 or set(cells) - set("of*"):
                    raise ValueError(f"scan rule {cells!r} must be 8 of 'o', 'f', '*'")
                match = np.ones(256, dtype=bool)
                for j, ch in enumerate(cells):
                    if ch != "*":
                        match &= rel[:, j] == (ch == "o")
                fresh = match & (table[:, start, side] == -2)
                table[fresh, start, side] = ring_of_rel[move] if move >= 0 else -1
    if (table == -2).any():
        raise ValueError("scan rules leave some neighbourhoods undecided")
    return table


def scan_reference(blocked: list[bool], start: int, side: int) -> int:
    """Loop reference of the compiled scan: first free ring cell from ``start`` turning ``side``."""
    turn = 1 if side == 0 else -1
    for j in range(8):
        k = (start + turn * j) % 8
        if not blocked[k]:
            return k
    return -1


# ---------------------------------------------------------------------------- our additions
#: The stages of ``CARulePolicy.act_batch`` a rule can act in, in order.
STAGES: Final = ("decide", "avoid", "aco", "give_way", "remember")


@dataclass(frozen=True)
class Parameter:
    """A parameter of the rules: its name (a keyword of ``CARulePolicy``), default and bounds
    (an integer parameter's value stays a Python ``int``)."""

    name: str
    default: float
    minimum: float
    maximum: float | None = None
    integer: bool = True
    doc: str = ""

    def check(self, value: Any) -> float:
        """``value`` checked (an error names the parameter and what is allowed)."""
        if self.integer:
            return check_int(self.name, value, minimum=int(self.minimum), maximum=_int_or_none(self.maximum))
        number = check_float(self.name, value, minimum=self.minimum)
        if self.maximum is not None and number > self.maximum:
            raise ValueError(f"{self.name} must be <= {self.maximum:g}, got {number:g}")
        return number


def _int_or_none(value: float | None) -> int | None:
    return None if value is None else int(value)


@dataclass(frozen=True)
class Addition:
    """One addition of ours to the chapter's rules, declared whole: what it does, the stage of
    ``CARulePolicy.act_batch`` where it acts, its parameters, the ``Memory`` fields it keeps and
    the additions it needs. A new rule is one declaration here, one function in the stage and
    one test."""

    name: str
    description: str
    stage: str
    parameters: tuple[Parameter, ...] = ()
    memory: tuple[str, ...] = ()
    needs: tuple[str, ...] = ()


#: The chapter's own parameters and memory (the rules of ``rules="paper"``).
PAPER_PARAMETERS: Final = (
    Parameter("alpha", 1.0, 0.0, integer=False, doc="exponent of the pheromone in the ACO rule (Eq. 9.4)"),
    Parameter("beta", 2.0, 0.0, integer=False, doc="exponent of the heuristic in the ACO rule (Eq. 9.4)"),
    Parameter(
        "wait_margin", 2, 0, doc="a robot waits for a formation neighbour behind it, but not one this close (cells)"
    ),
)
PAPER_MEMORY: Final = ("bypass", "side", "hit", "wall", "seen", "last_to_nest")
#: What the extended rules add to the chapter's (``CARulePolicy(rules="extended")``, the
#: default), in the order they act; ``rules="paper"`` has none of them. Each can be switched
#: off by name (``CARulePolicy(env, without=("turn_back",))``) or the set given outright
#: (``rules=("give_way", "jam")``).
DECLARED: Final[tuple[Addition, ...]] = (
    Addition(
        "final_approach",
        "within sync_distance of the nest formation control comes before pheromone, so every subgroup is back "
        "in line when it arrives",
        "decide",
        (Parameter("sync_distance", 3, 0, doc="cells from the nest where the final approach begins (0: never)"),),
    ),
    Addition(
        "leave_nearer",
        "a bypass also ends wherever the robot is nearer the nest than where it began, with its greedy move free, "
        "not only back on the start-nest line (DistBug's leaving rule beside Bug2's: every new hit point is "
        "nearer than the last, so the detour ends)",
        "decide",
    ),
    Addition(
        "look_twice",
        "a robot whose greedy move is blocked waits one step and looks again before it bypasses",
        "avoid",
        memory=("waited",),
    ),
    Addition(
        "mover_wait",
        "while the obstacles around a blocked robot change between looks (they move) it keeps waiting, up to "
        "mover_wait steps (needs look_twice)",
        "avoid",
        (Parameter("mover_wait", 5, 0, doc="steps a blocked robot waits for obstacles that move"),),
        memory=("waited",),
        needs=("look_twice",),
    ),
    Addition(
        "turn_back",
        "a bypass along the grid's edge that leads ever farther from the nest turns back with a growing allowance "
        "(turn_back * turn_growth**flips cells); a robot jammed head-on turns back once",
        "avoid",
        (
            Parameter("turn_back", 1, 0, doc="detour (cells) before a bypass along the edge turns back"),
            Parameter("turn_growth", 4, 1, 16, doc="factor by which the allowed detour grows at every turn"),
            Parameter("max_flips", 16, 0, 40, doc="cap of the turn-back count (the detour stays finite)"),
        ),
        memory=("flips", "stuck"),
    ),
    Addition(
        "edge_join",
        "a bypass turns back at the grid's edge only while the wall it follows joins the edge (the wall cell is "
        "an edge cell or touches one in view): round a wall that stands free of the edge, such as a box whose "
        "door faces away from the nest, the robot follows it to the end as Bug2 does (acts on turn_back; "
        "nothing without it)",
        "avoid",
    ),
    Addition(
        "wait_on_line",
        "a robot waits for a formation neighbour behind it only on its own line (start to nest) or within "
        "regroup_distance of the nest: one that a detour left off its line (leave_nearer, pheromone) goes on, so "
        "that it does not stand in the way of a neighbour still going round the obstacle; the subgroup falls "
        "back in line near the nest",
        "decide",
        (Parameter("regroup_distance", 6, 0, doc="cells from the nest within which a robot off its line waits again"),),
    ),
    Addition(
        "level_arrival",
        "on the final approach a robot also waits for a formation neighbour farther from its own nest than the "
        "robot is from its nest (the neighbour's nest lies from the robot's as the neighbour's start lay from the "
        "robot's start, remembered when it was released): level by the steps still to go, not only by the line, "
        "so a neighbour beside the robot but off to the side of its nest is waited for",
        "decide",
        (Parameter("level_patience", 4, 0, doc="steps in all a robot waits for a neighbour with more steps to go"),),
        memory=("spacing", "spacing_known", "level_waits"),
    ),
    Addition(
        "give_way",
        "a robot gives way to a robot earlier in reading order that could enter the same cell, for at most "
        "seen_patience steps to one it sees and patience to one it only hears of",
        "give_way",
        (
            Parameter("patience", 2, 0, doc="steps a robot gives way to a contender it only hears of"),
            Parameter("seen_patience", 4, 0, doc="steps a robot gives way to a robot it sees"),
        ),
        memory=("yields",),
    ),
    Addition(
        "jam",
        "a robot that has stood jam_limit steps before a robot on its wall-following path scans around robots too",
        "avoid",
        (Parameter("jam_limit", 1, 1, doc="steps with a robot on the chosen cell before scanning around it"),),
        memory=("stuck",),
    ),
    Addition(
        "bypass_end",
        "a bypass ends when no obstacle has been in sight for two steps (a moving obstacle went away)",
        "decide",
    ),
    Addition(
        "side_step",
        "a robot whose greedy move has held a robot for side_step steps steps around it (the first free cell from "
        "its greedy direction, turning to its slot's side)",
        "avoid",
        (Parameter("side_step", 3, 1, doc="steps a greedy move may hold a robot before stepping around it"),),
        memory=("stuck",),
    ),
    Addition(
        "formation_bound",
        "a robot does not wait for a formation neighbour that has stood still for still_limit steps (it waits "
        "itself or is blocked; on the final approach it does), nor longer than 2 * its distance + 4 steps in a row",
        "decide",
        (Parameter("still_limit", 4, 1, doc="steps a neighbour may stand still before nobody waits for it"),),
        memory=("still", "mates_last", "mates_heard", "formation_waits"),
    ),
)
#: The additions by name: name -> description.
ADDITIONS: Final[dict[str, str]] = {a.name: a.description for a in DECLARED}
#: Every parameter of the rules by name (the chapter's, then each addition's), with its defaults and bounds.
PARAMETERS: Final[dict[str, Parameter]] = {
    p.name: p for p in (*PAPER_PARAMETERS, *(q for a in DECLARED for q in a.parameters))
}
#: Every field of the policy's memory (the chapter's, then each addition's).
MEMORY: Final[tuple[str, ...]] = tuple(dict.fromkeys((*PAPER_MEMORY, *(m for a in DECLARED for m in a.memory))))
RULE_SETS: Final[dict[str, frozenset[str]]] = {"paper": frozenset(), "extended": frozenset(ADDITIONS)}
#: A rule set: a name of ``RULE_SETS`` or a collection of ``ADDITIONS`` names.
Rules = str | tuple[str, ...] | list[str] | frozenset[str]
#: Additions that only act with others on.
NEEDS: Final[dict[str, tuple[str, ...]]] = {a.name: a.needs for a in DECLARED if a.needs}


def rule_parameters(given: dict[str, Any]) -> dict[str, float]:
    """Every parameter of ``PARAMETERS``: the ``given`` values checked, the defaults for the rest;
    ``ValueError`` naming an unknown parameter and the allowed ones."""
    unknown = sorted(set(given) - set(PARAMETERS))
    if unknown:
        raise ValueError(f"CARulePolicy: unknown parameter(s) {', '.join(unknown)}; allowed: {', '.join(PARAMETERS)}")
    return {name: p.check(given[name]) if name in given else p.default for name, p in PARAMETERS.items()}


def rule_additions(rules: Rules, without: tuple[str, ...] | list[str] | str = ()) -> frozenset[str]:
    """The additions of ``rules`` (a name of ``RULE_SETS`` or a collection of ``ADDITIONS``
    names) minus ``without``; ``ValueError`` naming the allowed values otherwise."""
    allowed = ", ".join(ADDITIONS)
    if isinstance(rules, str):
        if rules not in RULE_SETS:
            sets = ", ".join(map(repr, RULE_SETS))
            raise ValueError(f"rules must be one of {sets} or a collection of additions ({allowed}); got {rules!r}")
        chosen = set(RULE_SETS[rules])
    else:
        chosen = set()
        for name in rules:
            if name not in ADDITIONS:
                raise ValueError(f"rules: unknown addition {name!r}; allowed: {allowed}")
            chosen.add(name)
    dropped = (without,) if isinstance(without, str) else tuple(without)
    for name in dropped:
        if name not in ADDITIONS:
            raise ValueError(f"without: unknown addition {name!r}; allowed: {allowed}")
    chosen -= set(dropped)
    for name, needed in NEEDS.items():
        missing = [n for n in needed if n not in chosen]
        if name in chosen and missing:
            raise ValueError(f"rules: addition {name!r} needs {missing[0]!r}; add it or drop {name!r}")
    return frozenset(chosen)


FAMILY_TABLE, DECISION_TABLE = compile_decisions()
SCAN_TABLE: Final = compile_scan()
