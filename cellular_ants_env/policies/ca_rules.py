"""The CA-rule policy: the paper's hand-built rules, acting on observations only.

``CARulePolicy(env, rules="paper")`` runs only what the chapter specifies; ``"extended"`` (the
default) adds the rules of :data:`~cellular_ants_env.policies.rules.ADDITIONS`, each switchable by
name (``without=("turn_back",)``). The description below is of the extended rules; the
additions are marked (ours).

Every step each robot applies the decision order of the paper's flowchart
(:data:`~cellular_ants_env.policies.rules.DECISION_RULES`):

1. **Collision avoidance** when an obstacle is in its Moore neighbourhood (or a bypass is under
   way). If its greedy move (one cell toward the nest, diagonal first) is free it takes it;
   otherwise it starts a bypass on the side given by its formation slot (right of centre goes
   right, left goes left; the centre robot takes the side with more free cells, ties to the
   right) and follows the obstacle's wall (:data:`~cellular_ants_env.policies.rules.SCAN_RULES`)
   until it is back on its straight line (start to nest) nearer the nest than where the bypass
   began (the Bug2 leaving rule), or (ours, ``leave_nearer``) anywhere nearer than that with its
   greedy move free (DistBug's).
2. **Pheromone following** when a front cell holds pheromone: the ACO transition rule (Eq.
   9.4) over the free front cells with pheromone, ``p_j ~ tau_j^alpha * eta_j^beta`` with
   ``eta_j = 1 / (1 + distance to the nest after the move)``, quantised to ``1 / L`` steps and
   sampled from the policy's seeded generator. Front cells are those whose move brings the
   robot nearer its nest along its greedy direction, excluding moves back along its heading.
3. **Formation control** otherwise: the robot reads its two formation neighbours' offsets
   (a communication) and waits while one of them is behind it along the direction of travel,
   else moves greedily; (ours, ``wait_on_line``) off its own line it waits only within
   ``regroup_distance`` of the nest. Slot swaps happen in the environment when a robot crosses its
   neighbour. On the final approach (within ``sync_distance`` of the nest) formation control
   takes precedence over pheromone, so every subgroup arrives together (ours); there (ours,
   ``level_arrival``) a robot waits for a neighbour with more steps to go to its nest than it
   has, whether or not that neighbour is behind in the line (the neighbour's nest lies one slot
   spacing from the robot's, heard at the release).

Before moving, a robot stays instead if its target holds a robot, or (ours, ``give_way``) if a
robot it knows of (one it sees, or a formation neighbour) that is earlier in reading order
(north first, then west) could move into the same cell; after ``patience`` such yields in a row
to a robot only heard of (``seen_patience`` to one it sees) it goes anyway, so that two robots
waiting for each other (e.g. a robot of the next subgroup right behind a blocked one) cannot jam
for good. Ours too: a bypass along the grid's edge that leads away from the nest turns back
(``turn_back``; round any other obstacle the robot follows the wall to the end, as Bug2 does); a
robot blocked by a robot for a while steps around it (``side_step``); formation waiting is
bounded (``formation_bound``). The memory per robot is small (:class:`Memory`): the bypass flag,
side, hit distance and the wall cell followed, how often the bypass turned back, the yield,
jam, mover-wait and formation-wait counts, what the robot saw last step (its obstacle pattern,
its offset to the nest, its neighbours' offsets), how long each neighbour stood still and the
slots' spacing heard at the release.

``act_batch`` runs the decision as named stages over all robots at once: :meth:`~CARulePolicy.perceive`
(the facts of the observation), ``_decide`` (which rule family fires), ``_avoid`` (collision
avoidance and wall following), ``_aco`` (pheromone following), ``_give_way`` (the yield rule),
and ``_remember`` (the memory for the next step). Formation control needs no stage of its own:
it either waits or takes the greedy move.
"""

from __future__ import annotations

from dataclasses import dataclass, fields
from functools import cached_property
from typing import Any

import numpy as np
import numpy.typing as npt

from cellular_ants_env.policies.base import ActArray, BasePolicy, ObsArray, observation_vector
from cellular_ants_env.policies.rules import (
    ACO,
    DECISION_TABLE,
    FAMILY_NAMES,
    FAMILY_TABLE,
    FOLLOW_WALL,
    FORMATION,
    GREEDY,
    GREEDY_OR_BYPASS,
    NONE,
    RING,
    RING_MOORE,
    RULE_SETS,
    SCAN_TABLE,
    WAIT,
    Rules,
    rule_additions,
    rule_parameters,
)
from cellular_ants_env.types import RING_OF_MOORE, moore_index

#: ``LEXI_BEFORE[k]``: ring cell k comes before the robot in reading order (north, then west).
LEXI_BEFORE = (RING[:, 0] < 0) | ((RING[:, 0] == 0) & (RING[:, 1] < 0))
#: ``TOUCHES[k, j]``: ring cells k and j are the same cell or Moore neighbours.
TOUCHES = np.abs(RING[:, None, :] - RING[None, :, :]).max(axis=-1) <= 1
#: ``CONTENDS[t, j]``: a robot on ring cell j, earlier in reading order, could also enter ring cell t.
CONTENDS = TOUCHES & ~np.eye(8, dtype=bool) & LEXI_BEFORE[None, :]


def wall_joins_edge(frame: BoolArr, wall: IntArr) -> BoolArr:
    """``(K,)``: the wall cell a robot follows (ring direction ``wall``, -1 none) is a cell of the
    grid's edge or touches one, as far as the robot sees (``frame``, ``(K, 8)``)."""
    return (wall >= 0) & (frame & TOUCHES[np.maximum(wall, 0)]).any(axis=1)


#: ``FORWARD[g]``: ring moves that bring a robot nearer along greedy direction g (-1: none).
FORWARD = np.vstack([(RING @ RING.T) > 0, np.zeros((1, 8), bool)])  # row -1 for "at the nest"
#: ``NOT_BACK[h]``: ring moves that do not go back against heading h (-1: no heading yet).
NOT_BACK = np.vstack([(RING @ RING.T) >= 0, np.ones((1, 8), bool)])
#: ``PLUS_SIDE[vertical]`` / ``MINUS_SIDE``: ring cells on the side of higher / lower slots.
PLUS_SIDE = np.stack([RING[:, 0] > 0, RING[:, 1] > 0])
MINUS_SIDE = np.stack([RING[:, 0] < 0, RING[:, 1] < 0])


def _earlier_ring() -> npt.NDArray[np.int64]:
    """``EARLIER_RING[m, k]``: ring index, one step earlier, of the cell now at ring k, for the
    robot's own move ``m`` (as a Moore index, see ``moore_index``); -1 out of view."""
    table = np.full((9, 8), -1, dtype=np.int64)
    for m in range(9):
        move = np.array([m // 3 - 1, m % 3 - 1])
        for k in range(8):
            earlier = RING[k] + move
            if np.abs(earlier).max() == 1:
                table[m, k] = RING_OF_MOORE[moore_index(earlier)]
    return table


EARLIER_RING = _earlier_ring()


def obstacles_changed(
    obstacle: npt.NDArray[np.bool_], seen: npt.NDArray[np.int64], moved: npt.NDArray[np.int64]
) -> npt.NDArray[np.bool_]:
    """Whether a Moore cell seen both last step and now changed between obstacle and free.

    ``seen`` is last step's obstacle ring pattern (-1 unknown), ``moved`` the robot's own move
    since then (``(K, 2)``; a jump of more than one cell, as after a slot swap, is unknown).
    """
    known = (seen >= 0) & (chebyshev(moved) <= 1)
    step = np.clip(moved, -1, 1)
    earlier = EARLIER_RING[moore_index(step)]  # (K, 8)
    was_blocked = ((np.maximum(seen, 0)[:, None] >> np.maximum(earlier, 0)) & 1).astype(bool)
    return ((earlier >= 0) & (was_blocked != obstacle)).any(axis=1) & known


#: The side of each formation neighbour in ``Percept.mates`` order: -1 left (the slot before), +1 right.
MATE_SIDE: tuple[int, int] = (-1, 1)


def bits(ring: npt.NDArray[np.bool_]) -> npt.NDArray[np.int64]:
    """``(K, 8)`` ring flags as 8-bit patterns (bit k = ring cell k)."""
    return np.packbits(ring, axis=1, bitorder="little")[:, 0].astype(np.int64)


def chebyshev(v: npt.NDArray[Any]) -> npt.NDArray[Any]:
    """``max(|v_row|, |v_col|)`` of ``(K, 2)`` offsets."""
    return np.maximum(np.abs(v[:, 0]), np.abs(v[:, 1]))


BoolArr = npt.NDArray[np.bool_]
IntArr = npt.NDArray[np.int64]
FloatArr = npt.NDArray[np.float64]


@dataclass
class Memory:
    """What each robot remembers from one step to the next, one row per robot.

    Attributes:
        bypass: following an obstacle's wall.
        side: the bypass side: 0 clockwise, 1 counter-clockwise (ring order).
        hit: remaining distance to the nest where the bypass began (Bug2's hit point).
        yields: consecutive steps it gave way to a contender.
        flips: times the current bypass has turned back (capped at ``max_flips``).
        stuck: consecutive steps a robot stood on the cell it chose.
        wall: ring direction of the wall cell being followed, -1 none.
        seen: last step's obstacle ring pattern (bits), -1 unknown.
        last_to_nest: ``(K, 2)`` last step's offset to the nest.
        waited: steps waited at a blocked cell for a moving obstacle.
        mates_last: ``(K, 2, 2)`` last step's offsets to the left and right neighbour (0 unheard).
        mates_heard: ``(K, 2)`` whether each neighbour was heard last step.
        still: ``(K, 2)`` consecutive steps each neighbour has not moved.
        formation_waits: consecutive steps waited for a formation neighbour.
        spacing: ``(K, 2)`` the offset from a slot's start (and nest) to the next slot's, as heard
            before the robot's first move (its left neighbour's offset negated, else its right one's).
        spacing_known: ``(K,)`` whether ``spacing`` holds it.
        level_waits: steps in all ``level_arrival`` has made the robot wait where the line's test would not.
    """

    bypass: BoolArr
    side: IntArr
    hit: FloatArr
    yields: IntArr
    flips: IntArr
    stuck: IntArr
    wall: IntArr
    seen: IntArr
    last_to_nest: IntArr
    waited: IntArr
    mates_last: IntArr
    mates_heard: BoolArr
    still: IntArr
    formation_waits: IntArr
    spacing: IntArr
    spacing_known: BoolArr
    level_waits: IntArr

    @classmethod
    def fresh(cls, n: int) -> Memory:
        """Memory of ``n`` robots that have seen nothing yet."""
        return cls(
            bypass=np.zeros(n, dtype=bool),
            side=np.zeros(n, dtype=np.int64),
            hit=np.zeros(n, dtype=np.float64),
            yields=np.zeros(n, dtype=np.int64),
            flips=np.zeros(n, dtype=np.int64),
            stuck=np.zeros(n, dtype=np.int64),
            wall=np.full(n, -1, dtype=np.int64),
            seen=np.full(n, -1, dtype=np.int64),
            last_to_nest=np.zeros((n, 2), dtype=np.int64),
            waited=np.zeros(n, dtype=np.int64),
            mates_last=np.zeros((n, 2, 2), dtype=np.int64),
            mates_heard=np.zeros((n, 2), dtype=bool),
            still=np.zeros((n, 2), dtype=np.int64),
            formation_waits=np.zeros(n, dtype=np.int64),
            spacing=np.zeros((n, 2), dtype=np.int64),
            spacing_known=np.zeros(n, dtype=bool),
            level_waits=np.zeros(n, dtype=np.int64),
        )

    @property
    def size(self) -> int:
        return len(self.bypass)

    def grow(self, n: int) -> None:
        """Make room for ``n`` robots (new rows start fresh)."""
        if n > self.size:
            extra = Memory.fresh(n - self.size)
            for name in MEMORY_FIELDS:
                setattr(self, name, np.concatenate([getattr(self, name), getattr(extra, name)]))

    def rows(self, rows: IntArr) -> Memory:
        """A copy of the memory of robots ``rows``."""
        return Memory(*[getattr(self, name)[rows] for name in MEMORY_FIELDS])

    def store(self, rows: IntArr, memory: Memory) -> None:
        """Write ``memory`` back as the memory of robots ``rows``."""
        for name in MEMORY_FIELDS:
            getattr(self, name)[rows] = getattr(memory, name)


#: The fields of ``Memory``, in order.
MEMORY_FIELDS: tuple[str, ...] = tuple(f.name for f in fields(Memory))


@dataclass
class Percept:
    """What ``K`` robots know this step, read off their observations (see ``CARulePolicy.perceive``).

    Ring arrays are ``(K, 8)`` in ring order; offsets ``(K, 2)`` are ``(d_row, d_col)``.
    """

    obstacle: BoolArr  # ring cells holding an obstacle (or the frame)
    frame: BoolArr  # ring cells of the frame (the grid's edge)
    robot: BoolArr  # ring cells holding a robot
    nest: BoolArr  # ring cells that are nest cells
    pheromone: npt.NDArray[np.float32]  # pheromone level of each ring cell
    to_nest: IntArr  # offset to the nest
    to_start: npt.NDArray[np.float32]  # offset to the slot's start
    line: IntArr  # the straight line start -> nest
    heading: IntArr  # the last move
    heading_ring: IntArr  # ring index of the last move, -1 before any
    active: BoolArr  # (K,) on the grid and not arrived
    greedy: IntArr  # (K,) ring index of the move toward the nest, -1 at the nest
    remaining: FloatArr  # (K,) Chebyshev distance to the nest
    on_line: BoolArr  # (K,) on the straight line start -> nest
    vertical: BoolArr  # (K,) the line runs north-south
    travel: IntArr  # unit direction of travel along the line's main axis
    slot: npt.NDArray[np.float32]  # (K,) slot minus the centre slot
    mates: tuple[tuple[IntArr, BoolArr], ...]  # (offset, heard) of the left and right neighbour

    @cached_property
    def greedy_blocked(self) -> BoolArr:
        """(K,) the cell of the greedy move holds an obstacle (read at ``greedy_safe``)."""
        return self.obstacle[np.arange(len(self.greedy)), self.greedy_safe]

    @property
    def greedy_safe(self) -> IntArr:
        """``greedy`` with -1 read as 0 (for indexing; masked where it matters)."""
        return np.maximum(self.greedy, 0)

    @property
    def axis(self) -> IntArr:
        """The formation axis, along which slots increase (``(K, 2)``)."""
        return np.where(self.vertical[:, None], [[0, 1]], [[1, 0]])


class CARulePolicy(BasePolicy):
    """The reference scripted agent (see the module docstring).

    Args:
        env: the env it acts in (for the observation layout and the agents).
        seed: seed of the ACO rule's random draws.
        rules: ``"extended"`` (the default: the chapter's rules and all of our additions,
            ``rules.ADDITIONS``), ``"paper"`` (only what the chapter specifies) or a collection
            of addition names.
        without: additions to switch off (e.g. ``("turn_back",)``), for ablations.
        **parameters: the rules' parameters by name (``rules.PARAMETERS``, each declared with its
            default, bounds and meaning: the chapter's ``alpha``, ``beta`` and ``wait_margin``,
            then those of each addition, ``rules.DECLARED``); an unknown name is an error.
    """

    name = "ca_rules"

    def __init__(
        self,
        env: Any,
        seed: int | None = 0,
        *,
        rules: Rules = "extended",
        without: tuple[str, ...] | list[str] | str = (),
        **parameters: float,
    ) -> None:
        super().__init__(env, seed)
        #: The additions to the chapter's rules in use (``rules.ADDITIONS`` names).
        self.additions = rule_additions(rules, without)
        #: ``"paper"``, ``"extended"`` or ``"custom"`` (another set of additions).
        self.rules = next((name for name, adds in RULE_SETS.items() if adds == self.additions), "custom")
        #: Every parameter of the rules (``rules.PARAMETERS``: the given values checked, defaults for the rest).
        self.parameters = rule_parameters(parameters)
        channels = ("obstacle", "robot", "nest", "pheromone")  # the ring cells of each, by name
        self._ring_columns = np.concatenate(
            [np.arange(self.layout.slices[c].start, self.layout.slices[c].stop)[RING_MOORE] for c in channels]
        )
        config = getattr(getattr(env, "unwrapped", env), "config", None)
        #: The env lets a diagonal move pass between two obstacle cells (``EnvConfig.corner_cutting``);
        #: where it does not, the robot knows its body cannot and counts such a cell as blocked.
        self.corner_cutting = bool(getattr(config, "corner_cutting", True))
        self.agents: list[str] = list(getattr(env, "possible_agents", []))
        self._row = {a: i for i, a in enumerate(self.agents)}
        self.memory = Memory.fresh(len(self.agents))
        #: Rule family that decided each robot's last action (``FAMILY_NAMES`` codes), by memory row.
        self.family = np.zeros(len(self.agents), dtype=np.int64)

    def reset(self) -> None:
        super().reset()
        self.memory = Memory.fresh(len(self.agents))
        self.family = np.zeros(len(self.agents), dtype=np.int64)

    def act(self, observations: dict[str, ObsArray]) -> dict[str, int]:
        if not observations:
            return {}
        names = list(observations)
        rows = np.array([self._row[a] for a in names], dtype=np.int64)
        actions = self.act_batch(np.stack([observation_vector(observations[a]) for a in names]), rows)
        return dict(zip(names, actions.tolist()))

    def families(self) -> dict[str, str]:
        """Rule family of each agent's last decision, by agent name."""
        return {a: FAMILY_NAMES[int(self.family[i])] for a, i in self._row.items()}

    # ------------------------------------------------------------------ the decision
    def act_batch(self, obs: ObsArray, rows: npt.NDArray[np.int64] | None = None) -> ActArray:
        """Actions for ``obs`` ``(K, D)``; ``rows`` are the robots' memory rows (default 0..K-1)."""
        k = len(obs)
        if rows is None:
            rows = np.arange(k)
        self.memory.grow(int(rows.max()) + 1 if k else 0)
        if len(self.family) < self.memory.size:
            self.family = np.concatenate([self.family, np.zeros(self.memory.size - len(self.family), np.int64)])
        # every robot in memory order (the usual case): work on the memory itself, not a copy
        whole = k == self.memory.size and bool((rows == np.arange(k)).all())
        mem = self.memory if whole else self.memory.rows(rows)
        p = self.perceive(obs)
        family, decision, candidates, was_bypassing = self._decide(p, mem)
        target, decision, follow, starting, wait_for_mover = self._avoid(p, mem, decision, was_bypassing)
        aco = np.flatnonzero(decision == ACO)
        if len(aco):
            target[aco] = self._aco(candidates[aco], p.pheromone[aco], p.to_nest[aco])
        go, yielding = self._give_way(p, mem, target)
        waits_in_line = (family == FORMATION) & (decision == WAIT)
        self._remember(p, mem, target, go, yielding, follow, starting, wait_for_mover, waits_in_line)
        if not whole:
            self.memory.store(rows, mem)
        self.family[rows] = family
        return np.where(go, target + 1, 0).astype(np.int64)

    def perceive(self, obs: ObsArray) -> Percept:
        """The facts of observations ``(K, D)`` the rules use."""
        k = len(obs)
        get = self.layout.get
        cells = np.take(obs, self._ring_columns, axis=1).reshape(k, 4, 8)  # obstacle, robot, nest, pheromone
        to_nest = get(obs, "to_nest").astype(np.int64)
        to_start = get(obs, "to_start")
        line = to_nest - to_start.astype(np.int64)  # start -> nest
        heading = get(obs, "heading").astype(np.int64)
        step = np.sign(to_nest)
        offset = -to_start  # start -> robot
        cross = offset[:, 0] * line[:, 1] - offset[:, 1] * line[:, 0]
        vertical = np.abs(line[:, 0]) >= np.abs(line[:, 1])
        travel = np.where(
            vertical[:, None],
            np.stack([np.sign(line[:, 0]), 0 * line[:, 0]], 1),
            np.stack([0 * line[:, 1], np.sign(line[:, 1])], 1),
        )
        mates = tuple(
            (get(obs, name).astype(np.int64), get(obs, f"{name}_present")[:, 0] > 0.5) for name in ("left", "right")
        )
        obstacle = cells[:, 0] > 0.5
        if not self.corner_cutting:  # a diagonal cell between two obstacle cells cannot be entered
            obstacle[:, 1::2] |= obstacle[:, 0::2] & np.roll(obstacle[:, 0::2], -1, axis=1)
        return Percept(
            obstacle=obstacle,
            frame=cells[:, 0] > 1.5,
            robot=cells[:, 1] > 0.5,
            nest=cells[:, 2] > 0.5,
            pheromone=cells[:, 3],
            to_nest=to_nest,
            to_start=to_start,
            line=line,
            heading=heading,
            heading_ring=RING_OF_MOORE[moore_index(heading)],
            active=(get(obs, "waiting")[:, 0] < 0.5) & (get(obs, "arrived")[:, 0] < 0.5),
            greedy=RING_OF_MOORE[moore_index(step)],
            remaining=chebyshev(to_nest).astype(np.float64),
            on_line=np.abs(cross) < 0.5 * np.hypot(line[:, 0], line[:, 1]),
            vertical=vertical,
            travel=travel,
            slot=get(obs, "slot_offset")[:, 0],
            mates=mates,
        )

    def _decide(self, p: Percept, mem: Memory) -> tuple[IntArr, IntArr, BoolArr, BoolArr]:
        """Which rule fires (``DECISION_TABLE``): returns the family and decision of each robot
        (-1 when it is not active), the pheromone candidates and who was bypassing last step.
        Ends bypasses that are over (updates ``mem.bypass``)."""
        k = len(p.active)
        # leave a bypass (Bug2): back on the line nearer than the hit point; if the way ahead is
        # blocked there (another obstacle), that is a new hit point
        # a wall out of sight two steps in a row cannot be followed (a moving obstacle went
        # away; round a corner the wall comes back into sight after one step): leave too
        obstacle_near = p.obstacle.any(axis=1)
        lost = ~obstacle_near & (mem.seen == 0) & ("bypass_end" in self.additions)
        nearer = p.remaining < mem.hit
        back = p.on_line & nearer
        if "leave_nearer" in self.additions:  # (ours, DistBug's rule) anywhere nearer, the greedy move free
            back |= nearer & (p.greedy >= 0) & ~p.greedy_blocked
        leave = mem.bypass & (back | lost)
        was_bypassing = mem.bypass
        mem.bypass = mem.bypass & ~leave & p.active

        forward = FORWARD[p.greedy]  # (K, 8): moves toward the nest
        not_back = NOT_BACK[p.heading_ring]
        candidates = forward & not_back & (p.pheromone > 0) & ~p.robot & ~p.obstacle
        pheromone_ahead = candidates.any(axis=1)
        near_nest = (p.remaining <= self.parameters["sync_distance"]) & ("final_approach" in self.additions)
        behind = np.zeros(k, dtype=bool)  # a neighbour behind, not so close that we are in its way
        bounded = "formation_bound" in self.additions
        level_wait = np.zeros(k, dtype=bool)
        # ``level_arrival`` (ours): near the nest, level by the steps still to go (past
        # level_patience steps of it, the line's test again: the spacing may be wrong)
        by_steps = near_nest & mem.spacing_known & (mem.level_waits < self.parameters["level_patience"])
        level = "level_arrival" in self.additions and bool(by_steps.any())
        for m, (mate, heard) in enumerate(p.mates):
            close = chebyshev(mate) <= self.parameters["wait_margin"]
            along = mate[:, 0] * p.travel[:, 0] + mate[:, 1] * p.travel[:, 1]
            waits_for = heard & (along < 0) & ~close
            not_too_long = mem.formation_waits < 2 * chebyshev(mate) + 4
            if bounded:  # not for a neighbour that stands still, nor for ever
                # (on the final approach a neighbour standing still is waiting for the line: wait on)
                stood_too_long = (mem.still[:, m] >= self.parameters["still_limit"]) & ~near_nest
                waits_for &= ~stood_too_long & not_too_long
            if "wait_on_line" in self.additions:  # off its line, farther than regroup_distance, it goes on
                waits_for &= p.on_line | (p.remaining <= self.parameters["regroup_distance"])
            if level:
                mate_nest = mem.spacing * MATE_SIDE[m]  # its nest from the robot's: one slot left or right
                farther = (chebyshev(p.to_nest - mate + mate_nest) > p.remaining) & heard & ~close
                if bounded:
                    farther &= not_too_long
                level_wait |= by_steps & farther & ~waits_for  # a wait the line's test would not make
                waits_for = np.where(by_steps, farther, waits_for)
            behind |= waits_for
        if level:
            mem.level_waits = mem.level_waits + (level_wait & p.active)
        facts = mem.bypass.astype(np.int64) | obstacle_near << 1 | pheromone_ahead << 2 | near_nest << 3 | behind << 4
        family = np.where(p.active, FAMILY_TABLE[facts], NONE)
        decision = np.where(p.active, DECISION_TABLE[facts], -1)
        return family, decision, candidates, was_bypassing

    def _avoid(
        self, p: Percept, mem: Memory, decision: IntArr, was_bypassing: BoolArr
    ) -> tuple[IntArr, IntArr, BoolArr, BoolArr, BoolArr]:
        """Collision avoidance: wait for moving obstacles, start a bypass where the greedy move
        is blocked, turn back a runaway bypass, follow the wall, step around a robot. Returns
        each robot's target ring cell (-1: stay; the greedy move for formation control), the
        decision (``WAIT`` where it waits for a mover), who follows a wall, who starts a bypass
        and who waits for a mover. Updates ``mem.bypass``, ``side``, ``hit`` and ``flips``."""
        decision, wait_for_mover = self._wait_for_movers(p, mem, decision, was_bypassing)
        starting = self._start_bypass(p, mem, decision, was_bypassing)
        if "turn_back" in self.additions:
            self._turn_back(p, mem, decision)
        mem.flips = np.where(starting | ~mem.bypass, 0, mem.flips)
        target, follow, greedy_move = self._follow_wall(p, mem, decision, starting)
        if "side_step" in self.additions:
            target = self._side_step(p, mem, target, greedy_move)
        return target, decision, follow, starting, wait_for_mover

    def _wait_for_movers(
        self, p: Percept, mem: Memory, decision: IntArr, was_bypassing: BoolArr
    ) -> tuple[IntArr, BoolArr]:
        """``look_twice`` and ``mover_wait``: a blocked robot first waits a step and looks again;
        if the obstacles around it changed while it stood still, they are moving and it keeps
        waiting (up to ``mover_wait`` steps) for them to pass; if not, it bypasses. Returns the
        decision (``WAIT`` for those) and who waits for a mover."""
        blocked_here = (decision == GREEDY_OR_BYPASS) & p.greedy_blocked
        probe = blocked_here & (mem.waited == 0) & ~was_bypassing  # a fresh hit: look once more
        probe &= "look_twice" in self.additions
        changed = np.zeros(len(decision), dtype=bool)
        looked = np.flatnonzero(blocked_here & (mem.waited > 0))
        if len(looked):
            moved = mem.last_to_nest[looked] - p.to_nest[looked]
            changed[looked] = obstacles_changed(p.obstacle[looked], mem.seen[looked], moved)
        keep_waiting = blocked_here & changed & ("mover_wait" in self.additions)
        wait_for_mover = (probe | keep_waiting) & (mem.waited < self.parameters["mover_wait"])
        return np.where(wait_for_mover, WAIT, decision), wait_for_mover

    def _start_bypass(self, p: Percept, mem: Memory, decision: IntArr, was_bypassing: BoolArr) -> BoolArr:
        """The chapter's bypass start: on the side of the slot (the centre robot takes the side
        with more free cells); a re-hit keeps its side (Bug2). Returns who starts one."""
        starting = (decision == GREEDY_OR_BYPASS) & p.greedy_blocked
        toward_plus = p.slot > 0
        centre = np.flatnonzero(starting & (p.slot == 0))
        if len(centre):
            up = p.vertical[centre].astype(np.int64)
            free_plus = (PLUS_SIDE[up] & ~p.obstacle[centre]).sum(axis=1)
            free_minus = (MINUS_SIDE[up] & ~p.obstacle[centre]).sum(axis=1)
            toward_plus[centre] = free_plus >= free_minus
        detour = p.axis * np.where(toward_plus, 1, -1)[:, None]
        step = np.sign(p.to_nest)
        turn = step[:, 0] * detour[:, 1] - step[:, 1] * detour[:, 0]  # > 0: counter-clockwise
        fresh = starting & ~was_bypassing  # a new obstacle; a re-hit keeps its side (Bug2)
        mem.side = np.where(fresh, (turn > 0).astype(np.int64), mem.side)
        mem.hit = np.where(starting, p.remaining, mem.hit)
        mem.bypass = mem.bypass | starting
        return starting

    def _turn_back(self, p: Percept, mem: Memory, decision: IntArr) -> None:
        """``turn_back``: a detour along the grid's edge that leads ever farther from the nest (a
        wall that joins the edge) turns back: the robot reverses along the wall and bypasses on
        the other side (the allowed detour grows at every turn, so some turn finds the way
        round); round an obstacle that does not touch the edge the robot follows the wall to the
        end, as Bug2 does; a robot jammed head-on in a corridor turns back too, unless it did.
        With ``edge_join`` the edge counts only while the followed wall joins it (seen from the
        robot: the wall cell is an edge cell or touches one), not whenever the edge is in view."""
        allowance = self.parameters["turn_back"] * np.power(float(self.parameters["turn_growth"]), mem.flips)
        # ``edge_join``: only along a wall that joins the edge (else any edge in view counts)
        along_edge = wall_joins_edge(p.frame, mem.wall) if "edge_join" in self.additions else p.frame.any(axis=1)
        runaway = ((p.remaining > mem.hit + allowance) & along_edge) | (
            (mem.stuck >= self.parameters["jam_limit"]) & (mem.flips == 0)
        )
        flip = (decision == FOLLOW_WALL) & runaway
        mem.side = np.where(flip, 1 - mem.side, mem.side)
        mem.flips = mem.flips + flip

    def _follow_wall(
        self, p: Percept, mem: Memory, decision: IntArr, starting: BoolArr
    ) -> tuple[IntArr, BoolArr, BoolArr]:
        """Wall following is Moore-neighbour tracing: the scan starts at the wall cell remembered
        from the last step (always adjacent) and turns away from it to the first free cell (when
        that cell has come free, a moving obstacle or a corner, the scan starts 90 degrees from
        the heading toward the wall side instead); with ``jam``, a robot that has been on the
        chosen cell scans around robots too. Returns the targets (the greedy move for the
        others), who follows a wall and who takes the greedy move."""
        lane = np.arange(len(decision))
        jammed = (mem.stuck >= self.parameters["jam_limit"]) & ("jam" in self.additions)
        pattern = np.where(jammed, bits(p.obstacle | p.robot), bits(p.obstacle))
        follow = decision == FOLLOW_WALL
        wall_blocked = (mem.wall >= 0) & p.obstacle[lane, np.maximum(mem.wall, 0)]
        toward_wall = (np.maximum(p.heading_ring, 0) + np.where(mem.side == 0, -2, 2)) % 8
        moved_before = np.abs(p.heading).sum(axis=1) > 0
        scan_start = np.where(
            follow,
            np.where(wall_blocked, mem.wall, np.where(moved_before, toward_wall, p.greedy_safe)),
            p.greedy_safe,
        )
        scanned = SCAN_TABLE[pattern, scan_start, mem.side]
        greedy_move = (decision == GREEDY) | (decision == GREEDY_OR_BYPASS)
        target = np.where(follow | starting, scanned, np.where(greedy_move, p.greedy, -1))
        return target, follow, greedy_move

    def _side_step(self, p: Percept, mem: Memory, target: IntArr, greedy_move: BoolArr) -> IntArr:
        """``side_step``: a robot whose greedy move has held a robot for ``side_step`` steps steps
        around it: the first free cell from the greedy direction, turning to its slot's side."""
        lane = np.arange(len(target))
        t_safe = np.maximum(target, 0)
        held = greedy_move & (target >= 0) & p.robot[lane, t_safe] & (mem.stuck >= self.parameters["side_step"])
        turn_side = (p.slot <= 0).astype(np.int64)
        around = SCAN_TABLE[bits(p.obstacle | p.robot), p.greedy_safe, turn_side]
        return np.where(held, around, target)

    def _give_way(self, p: Percept, mem: Memory, target: IntArr) -> tuple[BoolArr, BoolArr]:
        """Whether each robot goes to its target, and whether it gives way instead: a robot in
        the way, or a contender earlier in reading order that it sees (for ``seen_patience``
        steps) or only hears of (for ``patience`` steps: it may have arrived)."""
        lane = np.arange(len(target))
        has_target = target >= 0
        t_safe = np.maximum(target, 0)
        blocked_now = has_target & (p.robot[lane, t_safe] | p.obstacle[lane, t_safe])
        # a robot standing on a nest cell has arrived and will not move: it contends for nothing
        seen_contender = ((p.robot & ~p.nest) & CONTENDS[t_safe]).any(axis=1)
        heard_contender = np.zeros(len(target), dtype=bool)  # formation neighbours out of sight
        move = RING[t_safe]
        for mate, heard in p.mates:
            out_of_sight = chebyshev(mate) > 1
            gap = chebyshev(move - mate)
            near_target = (gap <= 1) & (gap > 0)
            earlier = (mate[:, 0] < 0) | ((mate[:, 0] == 0) & (mate[:, 1] < 0))
            heard_contender |= heard & out_of_sight & near_target & earlier
        yielding = (
            ("give_way" in self.additions)
            & has_target
            & ~blocked_now
            & (
                (seen_contender & (mem.yields < self.parameters["seen_patience"]))
                | (heard_contender & (mem.yields < self.parameters["patience"]))
            )
        )
        return has_target & ~blocked_now & ~yielding, yielding

    def _remember(
        self,
        p: Percept,
        mem: Memory,
        target: IntArr,
        go: BoolArr,
        yielding: BoolArr,
        follow: BoolArr,
        starting: BoolArr,
        wait_for_mover: BoolArr,
        waits_in_line: BoolArr,
    ) -> None:
        """The memory for the next step (see :class:`Memory`)."""
        lane = np.arange(len(target))
        has_target = target >= 0
        t_safe = np.maximum(target, 0)
        mem.bypass = mem.bypass & p.active
        mem.yields = np.where(yielding, mem.yields + 1, 0)
        mem.flips = np.minimum(mem.flips, self.parameters["max_flips"])
        mem.stuck = np.where(has_target & p.robot[lane, t_safe], mem.stuck + 1, 0)
        mem.seen = bits(p.obstacle)
        # a neighbour stood still when its offset changed by exactly the robot's own move
        # (a jump, as after a slot swap, counts as moving)
        moved = mem.last_to_nest - p.to_nest  # the robot's own move since last step
        fresh = None  # ``level_arrival``: released and not moved yet, the robot and its neighbours on their starts
        if "level_arrival" in self.additions:
            fresh = ~mem.spacing_known & np.all(p.to_start == 0, axis=1) & np.all(p.heading == 0, axis=1)
            fresh = fresh if fresh.any() else None
        for m, (mate, heard) in enumerate(p.mates):
            stood = heard & mem.mates_heard[:, m] & (chebyshev(moved) <= 1)
            stood &= np.all(mate + moved == mem.mates_last[:, m], axis=1)
            mem.still[:, m] = np.where(stood, mem.still[:, m] + 1, 0)
            mem.mates_last[:, m] = mate
            mem.mates_heard[:, m] = heard
            if fresh is not None:
                at_start = fresh & heard & ~mem.spacing_known
                mem.spacing = np.where(at_start[:, None], mate * MATE_SIDE[m], mem.spacing)
                mem.spacing_known |= at_start
        mem.formation_waits = np.where(waits_in_line, mem.formation_waits + 1, 0)
        mem.last_to_nest = p.to_nest
        mem.waited = np.where(wait_for_mover, mem.waited + 1, 0)
        # the cell scanned just before the chosen one (blocked, or the best guess) is the wall;
        # seen from the new cell it is a Moore neighbour again
        turn_dir = np.where(mem.side == 0, 1, -1)
        before = RING[(t_safe - turn_dir) % 8] - RING[t_safe]  # (K, 2), Chebyshev norm 1
        next_wall = RING_OF_MOORE[moore_index(before)]
        walled = go & (follow | starting)
        mem.wall = np.where(mem.bypass, np.where(walled, next_wall, np.where(starting, p.greedy, mem.wall)), -1)

    def _aco(
        self, candidates: npt.NDArray[np.bool_], pheromone: npt.NDArray[np.float32], to_nest: npt.NDArray[np.int64]
    ) -> npt.NDArray[np.int64]:
        """Ring cell chosen by Eq. 9.4 among ``candidates`` (K, 8), quantised to 1/L steps."""
        d_row = to_nest[:, 0:1] - RING[:, 0]  # (K, 8) offset to the nest after each move
        d_col = to_nest[:, 1:2] - RING[:, 1]
        eta = 1.0 / (1.0 + np.sqrt(d_row * d_row + d_col * d_col))
        tau = pheromone.astype(np.float64)
        weight = np.where(
            candidates,
            (tau if self.parameters["alpha"] == 1.0 else tau ** self.parameters["alpha"])
            * eta ** self.parameters["beta"],
            0.0,
        )
        prob = weight / np.maximum(weight.sum(axis=1, keepdims=True), 1e-300)
        quantised = np.floor(prob * self.layout.levels + 0.5)
        none = quantised.sum(axis=1) == 0  # every share rounds to 0: take the most likely cell
        if none.any():
            quantised[none] = prob[none] == prob[none].max(axis=1, keepdims=True)
        cumulative = np.cumsum(quantised, axis=1)
        draw = self.rng.random(len(candidates)) * cumulative[:, -1]
        choice = (cumulative <= draw[:, None]).sum(axis=1)
        return np.minimum(choice, 7)
