"""The CA-rule policy: the paper's hand-built rules, acting on observations only.

Every step each robot applies the decision order of the paper's flowchart
(:data:`~cellular_ants_env.policies.rules.DECISION_RULES`):

1. **Collision avoidance** when an obstacle is in its Moore neighbourhood (or a bypass is under
   way). If its greedy move (one cell toward the nest, diagonal first) is free it takes it;
   otherwise it starts a bypass on the side given by its formation slot (right of centre goes
   right, left goes left; the centre robot takes the side with more free cells, ties to the
   right) and follows the obstacle's wall (:data:`~cellular_ants_env.policies.rules.SCAN_RULES`)
   until it is back on its straight line (start to nest) nearer the nest than where the bypass
   began, with the greedy move free (the Bug2 leaving rule).
2. **Pheromone following** when a front cell holds pheromone: the ACO transition rule (Eq.
   9.4) over the free front cells with pheromone, ``p_j ~ tau_j^alpha * eta_j^beta`` with
   ``eta_j = 1 / (1 + distance to the nest after the move)``, quantised to ``1 / L`` steps and
   sampled from the policy's seeded generator. Front cells are those whose move brings the
   robot nearer its nest along its greedy direction, excluding moves back along its heading.
3. **Formation control** otherwise: the robot reads its two formation neighbours' offsets
   (a communication) and waits while one of them is behind it along the direction of travel,
   else moves greedily. Slot swaps happen in the environment when a robot crosses its
   neighbour. On the final approach (within ``sync_distance`` of the nest) formation control
   takes precedence over pheromone, so every subgroup arrives together (ours).

Before moving, a robot stays instead if its target holds a robot, or if a robot it knows of
(one it sees, or a formation neighbour) that is earlier in reading order (north first, then
west) could move into the same cell; after ``patience`` such yields in a row to a robot only
heard of (``seen_patience`` to one it sees) it goes anyway, so that two robots waiting for
each other (e.g. a robot of the next subgroup right behind a blocked one) cannot jam for good.
The memory per robot is small: the bypass flag, side and hit distance, and the yield count.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import numpy.typing as npt

from cellular_ants_env.errors import check_float, check_int
from cellular_ants_env.policies.base import ActArray, BasePolicy, ObsArray
from cellular_ants_env.policies.rules import (
    ACO,
    DECISION_TABLE,
    FAMILY_NAMES,
    FAMILY_TABLE,
    FOLLOW_WALL,
    GREEDY,
    GREEDY_OR_BYPASS,
    NONE,
    RING,
    RING_MOORE,
    SCAN_TABLE,
    WAIT,
)
from cellular_ants_env.types import ACTION_OF_STEP

RING_OF_STEP = ACTION_OF_STEP - 1  # (d_row + 1) * 3 + (d_col + 1) -> ring index, -1 for (0, 0)
#: ``LEXI_BEFORE[k]``: ring cell k comes before the robot in reading order (north, then west).
LEXI_BEFORE = (RING[:, 0] < 0) | ((RING[:, 0] == 0) & (RING[:, 1] < 0))
#: ``CONTENDS[t, j]``: a robot on ring cell j, earlier in reading order, could also enter ring cell t.
CONTENDS = (np.abs(RING[:, None, :] - RING[None, :, :]).max(axis=-1) <= 1) & (np.arange(8)[:, None] != np.arange(8))
CONTENDS &= LEXI_BEFORE[None, :]


#: ``FORWARD[g]``: ring moves that bring a robot nearer along greedy direction g (-1: none).
FORWARD = np.vstack([(RING @ RING.T) > 0, np.zeros((1, 8), bool)])  # row -1 for "at the nest"
#: ``NOT_BACK[h]``: ring moves that do not go back against heading h (-1: no heading yet).
NOT_BACK = np.vstack([(RING @ RING.T) >= 0, np.ones((1, 8), bool)])
#: ``PLUS_SIDE[vertical]`` / ``MINUS_SIDE``: ring cells on the side of higher / lower slots.
PLUS_SIDE = np.stack([RING[:, 0] > 0, RING[:, 1] > 0])
MINUS_SIDE = np.stack([RING[:, 0] < 0, RING[:, 1] < 0])


def _earlier_ring() -> npt.NDArray[np.int64]:
    """``EARLIER_RING[m, k]``: ring index, one step earlier, of the cell now at ring k, for the
    robot's own move ``m`` (as a ``(d_row + 1) * 3 + (d_col + 1)`` index); -1 out of view."""
    table = np.full((9, 8), -1, dtype=np.int64)
    for m in range(9):
        move = np.array([m // 3 - 1, m % 3 - 1])
        for k in range(8):
            earlier = RING[k] + move
            if np.abs(earlier).max() == 1:
                table[m, k] = RING_OF_STEP[(earlier[0] + 1) * 3 + (earlier[1] + 1)]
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
    earlier = EARLIER_RING[(step[:, 0] + 1) * 3 + (step[:, 1] + 1)]  # (K, 8)
    was_blocked = ((np.maximum(seen, 0)[:, None] >> np.maximum(earlier, 0)) & 1).astype(bool)
    return ((earlier >= 0) & (was_blocked != obstacle)).any(axis=1) & known


def bits(ring: npt.NDArray[np.bool_]) -> npt.NDArray[np.int64]:
    """``(K, 8)`` ring flags as 8-bit patterns (bit k = ring cell k)."""
    return np.packbits(ring, axis=1, bitorder="little")[:, 0].astype(np.int64)


def chebyshev(v: npt.NDArray[Any]) -> npt.NDArray[Any]:
    """``max(|v_row|, |v_col|)`` of ``(K, 2)`` offsets."""
    return np.maximum(np.abs(v[:, 0]), np.abs(v[:, 1]))


#: Per-robot memory: name -> (dtype, initial value, trailing shape).
MEMORY_FIELDS: dict[str, tuple[type, Any, tuple[int, ...]]] = {
    "bypass": (bool, False, ()),  # following a wall
    "side": (np.int64, 0, ()),  # scan side: 0 clockwise, 1 counter-clockwise
    "hit": (np.float64, 0.0, ()),  # remaining distance where the bypass began
    "yields": (np.int64, 0, ()),  # consecutive yields to a robot only heard of
    "flips": (np.int64, 0, ()),  # times the bypass has turned back
    "stuck": (np.int64, 0, ()),  # consecutive steps with a robot on the chosen cell
    "wall": (np.int64, -1, ()),  # ring direction of the wall cell being followed
    "seen": (np.int64, -1, ()),  # last step's obstacle ring pattern (bits), -1 unknown
    "last_to_nest": (np.int64, 0, (2,)),  # last step's offset to the nest
    "waited": (np.int64, 0, ()),  # steps waited at a blocked cell
}


class Memory:
    """Per-robot memory, one row per robot (see ``MEMORY_FIELDS``)."""

    bypass: npt.NDArray[np.bool_]
    side: npt.NDArray[np.int64]
    hit: npt.NDArray[np.float64]
    yields: npt.NDArray[np.int64]
    flips: npt.NDArray[np.int64]
    stuck: npt.NDArray[np.int64]
    wall: npt.NDArray[np.int64]
    seen: npt.NDArray[np.int64]
    last_to_nest: npt.NDArray[np.int64]
    waited: npt.NDArray[np.int64]

    def __init__(self, n: int) -> None:
        self.size = n
        for name, (dtype, fill, tail) in MEMORY_FIELDS.items():
            setattr(self, name, np.full((n, *tail), fill, dtype=dtype))

    def grow(self, n: int) -> None:
        """Make room for ``n`` robots (new rows start fresh)."""
        if n > self.size:
            extra = Memory(n - self.size)
            for name in MEMORY_FIELDS:
                setattr(self, name, np.concatenate([getattr(self, name), getattr(extra, name)]))
            self.size = n


class CARulePolicy(BasePolicy):
    """The reference scripted agent (see the module docstring)."""

    name = "ca_rules"

    def __init__(
        self,
        env: Any,
        seed: int | None = 0,
        *,
        alpha: float = 1.0,
        beta: float = 2.0,
        sync_distance: int = 3,
        patience: int = 2,
        seen_patience: int = 4,
        turn_back: int = 1,
        jam_limit: int = 1,
        mover_wait: int = 5,
    ) -> None:
        super().__init__(env, seed)
        self.alpha = check_float("alpha", alpha, minimum=0.0)
        self.beta = check_float("beta", beta, minimum=0.0)
        self.sync_distance = check_int("sync_distance", sync_distance, minimum=0)
        self.patience = check_int("patience", patience, minimum=0)
        self.seen_patience = check_int("seen_patience", seen_patience, minimum=0)
        self.turn_back = check_int("turn_back", turn_back, minimum=0)
        self.jam_limit = check_int("jam_limit", jam_limit, minimum=1)
        self.mover_wait = check_int("mover_wait", mover_wait, minimum=0)
        channels = ("obstacle", "robot", "nest", "pheromone")  # the ring cells of each, by name
        self._ring_columns = np.concatenate(
            [np.arange(self.layout.slices[c].start, self.layout.slices[c].stop)[RING_MOORE] for c in channels]
        )
        self.agents: list[str] = list(getattr(env, "possible_agents", []))
        self._row = {a: i for i, a in enumerate(self.agents)}
        self.memory = Memory(len(self.agents))
        #: Rule family that decided each robot's last action (``FAMILY_NAMES``), by memory row.
        self.family = np.zeros(len(self.agents), dtype=np.int64)

    def reset(self) -> None:
        super().reset()
        self.memory = Memory(len(self.agents))
        self.family = np.zeros(len(self.agents), dtype=np.int64)

    def act(self, observations: dict[str, ObsArray]) -> dict[str, int]:
        if not observations:
            return {}
        names = list(observations)
        rows = np.array([self._row[a] for a in names], dtype=np.int64)
        actions = self.act_batch(np.stack([observations[a] for a in names]), rows)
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
        if len(self.family) < len(self.memory.bypass):
            self.family = np.concatenate([self.family, np.zeros(len(self.memory.bypass) - len(self.family), np.int64)])
        get = self.layout.get
        mem = self.memory
        bypass, side, hit, yields = mem.bypass[rows], mem.side[rows], mem.hit[rows], mem.yields[rows]
        flips, stuck, wall = mem.flips[rows], mem.stuck[rows], mem.wall[rows]
        seen, last_to_nest, waited = mem.seen[rows], mem.last_to_nest[rows], mem.waited[rows]

        cells = np.take(obs, self._ring_columns, axis=1).reshape(k, 4, 8)  # obstacle, robot, nest, pheromone
        obstacle, robot, nest = cells[:, 0] > 0.5, cells[:, 1] > 0.5, cells[:, 2] > 0.5  # (K, 8)
        pheromone = cells[:, 3]
        to_nest = get(obs, "to_nest").astype(np.int64)
        line = to_nest - get(obs, "to_start").astype(np.int64)  # start -> nest
        heading = get(obs, "heading").astype(np.int64)
        active = (get(obs, "waiting")[:, 0] < 0.5) & (get(obs, "arrived")[:, 0] < 0.5)
        lane = np.arange(k)

        # where the robot wants to go, and where it stands
        step = np.sign(to_nest)
        greedy = RING_OF_STEP[(step[:, 0] + 1) * 3 + (step[:, 1] + 1)]  # (K,) ring, -1 at the nest
        greedy_safe = np.maximum(greedy, 0)
        greedy_blocked = obstacle[lane, greedy_safe]
        remaining = chebyshev(to_nest).astype(np.float64)
        offset = -get(obs, "to_start")  # start -> robot
        cross = offset[:, 0] * line[:, 1] - offset[:, 1] * line[:, 0]
        on_line = np.abs(cross) < 0.5 * np.hypot(line[:, 0], line[:, 1])
        vertical = np.abs(line[:, 0]) >= np.abs(line[:, 1])
        travel = np.where(
            vertical[:, None],
            np.stack([np.sign(line[:, 0]), 0 * line[:, 0]], 1),
            np.stack([0 * line[:, 1], np.sign(line[:, 1])], 1),
        )  # (K, 2) unit
        axis = np.where(vertical[:, None], [[0, 1]], [[1, 0]])  # formation axis: slots increase

        # leave a bypass (Bug2): back on the line nearer than the hit point; if the way ahead is
        # blocked there (another obstacle), that is a new hit point
        # a wall out of sight two steps in a row cannot be followed (a moving obstacle went
        # away; round a corner the wall comes back into sight after one step): leave too
        obstacle_near = obstacle.any(axis=1)
        lost = ~obstacle_near & (seen == 0)
        leave = bypass & ((on_line & (remaining < hit)) | lost)
        was_bypassing = bypass
        bypass = bypass & ~leave & active

        # facts of the decision table
        forward = FORWARD[greedy]  # (K, 8): moves toward the nest
        not_back = NOT_BACK[RING_OF_STEP[(heading[:, 0] + 1) * 3 + (heading[:, 1] + 1)]]
        candidates = forward & not_back & (pheromone > 0) & ~robot & ~obstacle
        pheromone_ahead = candidates.any(axis=1)
        near_nest = remaining <= self.sync_distance
        behind = np.zeros(k, dtype=bool)  # a neighbour behind, not so close that we are in its way
        for name in ("left", "right"):
            mate = get(obs, name)
            close = chebyshev(mate) <= 2
            along = mate[:, 0] * travel[:, 0] + mate[:, 1] * travel[:, 1]
            behind |= (get(obs, f"{name}_present")[:, 0] > 0.5) & (along < 0) & ~close
        facts = bypass.astype(np.int64) | obstacle_near << 1 | pheromone_ahead << 2 | near_nest << 3 | behind << 4
        family = np.where(active, FAMILY_TABLE[facts], NONE)
        decision = np.where(active, DECISION_TABLE[facts], -1)

        # avoidance: start a bypass where the greedy move is blocked
        # a blocked robot first waits a step and looks again: if the obstacles around it changed
        # while it stood still, they are moving and it keeps waiting (up to ``mover_wait``
        # steps) for them to pass; if not, it bypasses
        pattern_now = bits(obstacle)
        blocked_here = (decision == GREEDY_OR_BYPASS) & greedy_blocked
        probe = blocked_here & (waited == 0) & ~was_bypassing  # a fresh hit: look once more
        changed = np.zeros(k, dtype=bool)
        looked = np.flatnonzero(blocked_here & (waited > 0))
        if len(looked):
            moved = last_to_nest[looked] - to_nest[looked]
            changed[looked] = obstacles_changed(obstacle[looked], seen[looked], moved)
        wait_for_mover = (probe | (blocked_here & changed)) & (waited < self.mover_wait)
        decision = np.where(wait_for_mover, WAIT, decision)
        starting = (decision == GREEDY_OR_BYPASS) & greedy_blocked
        slot = get(obs, "slot_offset")[:, 0]
        toward_plus = slot > 0
        centre = np.flatnonzero(starting & (slot == 0))  # the centre robot: the side with more free cells
        if len(centre):
            up = vertical[centre].astype(np.int64)
            free_plus = (PLUS_SIDE[up] & ~obstacle[centre]).sum(axis=1)
            free_minus = (MINUS_SIDE[up] & ~obstacle[centre]).sum(axis=1)
            toward_plus[centre] = free_plus >= free_minus
        detour = axis * np.where(toward_plus, 1, -1)[:, None]
        turn = step[:, 0] * detour[:, 1] - step[:, 1] * detour[:, 0]  # > 0: counter-clockwise
        fresh = starting & ~was_bypassing  # a new obstacle; a re-hit keeps its side (Bug2)
        side = np.where(fresh, (turn > 0).astype(np.int64), side)
        hit = np.where(starting, remaining, hit)
        bypass = bypass | starting

        # a detour that leads ever farther from the nest (e.g. along a wall that joins the grid's
        # edge) turns back: the robot reverses along the wall and bypasses on the other side (the
        # allowed detour doubles at every turn, so some turn finds the way round); a robot jammed
        # head-on in a corridor turns back too, unless it already did
        runaway = (remaining > hit + self.turn_back * 2**flips) | ((stuck >= self.jam_limit) & (flips == 0))
        flip = (decision == FOLLOW_WALL) & runaway
        side = np.where(flip, 1 - side, side)
        flips = np.where(starting | ~bypass, 0, flips + flip)

        jammed = stuck >= self.jam_limit  # a robot has been on the chosen cell: scan around it too
        pattern = np.where(jammed, bits(obstacle | robot), pattern_now)
        # wall following is Moore-neighbour tracing: the scan starts at the wall cell remembered
        # from the last step (always adjacent) and turns away from it to the first free cell
        # (when that cell has come free, a moving obstacle or a corner, the scan starts 90 degrees
        # from the heading toward the wall side instead)
        follow = decision == FOLLOW_WALL
        wall_blocked = (wall >= 0) & obstacle[lane, np.maximum(wall, 0)]
        heading_ring = np.maximum(RING_OF_STEP[(heading[:, 0] + 1) * 3 + (heading[:, 1] + 1)], 0)
        toward_wall = (heading_ring + np.where(side == 0, -2, 2)) % 8
        moved_before = np.abs(heading).sum(axis=1) > 0
        scan_start = np.where(
            follow, np.where(wall_blocked, wall, np.where(moved_before, toward_wall, greedy_safe)), greedy_safe
        )
        scanned = SCAN_TABLE[pattern, scan_start, side]
        target = np.where(
            follow | starting, scanned, np.where((decision == GREEDY) | (decision == GREEDY_OR_BYPASS), greedy, -1)
        )

        # pheromone: the ACO transition rule, quantised
        aco = np.flatnonzero(decision == ACO)
        if len(aco):
            target[aco] = self._aco(candidates[aco], pheromone[aco], to_nest[aco])

        # a robot in the way, or a contender earlier in reading order: stay
        has_target = target >= 0
        t_safe = np.maximum(target, 0)
        blocked_now = has_target & (robot[lane, t_safe] | obstacle[lane, t_safe])
        # a robot standing on a nest cell has arrived and will not move: it contends for nothing
        seen_contender = ((robot & ~nest) & CONTENDS[t_safe]).any(axis=1)
        heard_contender = np.zeros(k, dtype=bool)  # formation neighbours out of sight
        move = RING[t_safe]
        for name in ("left", "right"):
            mate = get(obs, name).astype(np.int64)
            present = get(obs, f"{name}_present")[:, 0] > 0.5
            out_of_sight = chebyshev(mate) > 1
            gap = chebyshev(move - mate)
            near_target = (gap <= 1) & (gap > 0)
            earlier = (mate[:, 0] < 0) | ((mate[:, 0] == 0) & (mate[:, 1] < 0))
            heard_contender |= present & out_of_sight & near_target & earlier
        # yield to a robot in sight for ``seen_patience`` steps, to one only heard of (it may
        # have arrived) for ``patience`` steps
        yielding = (
            has_target
            & ~blocked_now
            & ((seen_contender & (yields < self.seen_patience)) | (heard_contender & (yields < self.patience)))
        )
        go = has_target & ~blocked_now & ~yielding
        actions = np.where(go, target + 1, 0)

        mem.bypass[rows] = bypass & active
        mem.side[rows] = side
        mem.hit[rows] = hit
        mem.yields[rows] = np.where(yielding, yields + 1, 0)
        mem.flips[rows] = np.minimum(flips, 16)
        mem.stuck[rows] = np.where(has_target & robot[lane, t_safe], stuck + 1, 0)
        mem.seen[rows] = pattern_now
        mem.last_to_nest[rows] = to_nest
        mem.waited[rows] = np.where(wait_for_mover, waited + 1, 0)
        # the cell scanned just before the chosen one (blocked, or the best guess) is the wall;
        # seen from the new cell it is a Moore neighbour again
        turn_dir = np.where(side == 0, 1, -1)
        before = RING[(t_safe - turn_dir) % 8] - RING[t_safe]  # (K, 2), Chebyshev norm 1
        next_wall = RING_OF_STEP[(before[:, 0] + 1) * 3 + (before[:, 1] + 1)]
        walled = go & (follow | starting)
        mem.wall[rows] = np.where(bypass & active, np.where(walled, next_wall, np.where(starting, greedy, wall)), -1)
        self.family[rows] = family
        return actions.astype(np.int64)

    def _aco(
        self, candidates: npt.NDArray[np.bool_], pheromone: npt.NDArray[np.float32], to_nest: npt.NDArray[np.int64]
    ) -> npt.NDArray[np.int64]:
        """Ring cell chosen by Eq. 9.4 among ``candidates`` (K, 8), quantised to 1/L steps."""
        d_row = to_nest[:, 0:1] - RING[:, 0]  # (K, 8) offset to the nest after each move
        d_col = to_nest[:, 1:2] - RING[:, 1]
        eta = 1.0 / (1.0 + np.sqrt(d_row * d_row + d_col * d_col))
        tau = pheromone.astype(np.float64)
        weight = np.where(candidates, (tau if self.alpha == 1.0 else tau**self.alpha) * eta**self.beta, 0.0)
        prob = weight / np.maximum(weight.sum(axis=1, keepdims=True), 1e-300)
        quantised = np.floor(prob * self.layout.levels + 0.5)
        none = quantised.sum(axis=1) == 0  # every share rounds to 0: take the most likely cell
        if none.any():
            quantised[none] = prob[none] == prob[none].max(axis=1, keepdims=True)
        cumulative = np.cumsum(quantised, axis=1)
        draw = self.rng.random(len(candidates)) * cumulative[:, -1]
        choice = (cumulative <= draw[:, None]).sum(axis=1)
        return np.minimum(choice, 7)
