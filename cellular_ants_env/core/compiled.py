"""The grid step as one compiled kernel (numba), over the world's and the scoring's arrays.

:func:`grid_step` does in one call what :meth:`World.step <cellular_ants_env.core.world.World.step>`,
:meth:`Scoring.score <cellular_ants_env.backends.scoring.Scoring.score>` and
:meth:`Observer.observe <cellular_ants_env.core.observe.Observer.observe>` do with numpy, in the
same order and with the same arithmetic (float32 where numpy computes in float32), robot by
robot in plain loops: the moves and their conflicts, the trail, arrivals, slot swaps, moving
obstacles, releases, the rewards and episode sums, the observations and the action masks.
The numpy path is the reference: ``tests/test_compiled.py`` steps both side by side on every
preset and family, both slot-swap settings and batches of several maps, and compares every
output and every state array exactly.

numba is an accelerator, not a requirement (the ``fast`` extra): without it :data:`AVAILABLE`
is False and the grid backend takes the numpy path. Kernels are compiled on first use in a
process and cached on disk next to this file (``__pycache__``; where that is not writable,
numba's user-wide cache directory; ``NUMBA_CACHE_DIR`` overrides both).
"""

from __future__ import annotations

import math
from typing import Any, Final

import numpy as np

from cellular_ants_env.core.observe import CODE_CHANNELS
from cellular_ants_env.core.world import CLOSED, MOVER, ROBOT, WALL
from cellular_ants_env.layout import MATE_CELLS, NEAR_CELLS, ObservationLayout
from cellular_ants_env.types import ACTIVE, ARRIVED, MOORE_OF_ACTION, MOVE_LENGTHS, MOVES, WAITING

try:
    import numba

    AVAILABLE: Final[bool] = True
except ImportError:  # pragma: no cover - exercised on installs without the fast extra
    numba = None  # type: ignore[assignment]
    AVAILABLE = False  # type: ignore[misc]


def _jit(fn: Any) -> Any:
    """``fn`` compiled on first call and cached on disk; where no cache directory is writable
    (numba then refuses ``cache=True``) compiled in every process instead; ``fn`` itself
    without numba."""
    if not AVAILABLE:
        return fn
    try:
        return numba.njit(cache=True, nogil=True)(fn)
    except RuntimeError:  # "cannot cache function ...: no locator available"
        return numba.njit(cache=False, nogil=True)(fn)


_AT = {name: sl.start for name, sl in ObservationLayout(1, 1, 1, 1).slices.items()}  # offsets: size-free
O_OBSTACLE, O_ROBOT, O_NEST, O_PHER = _AT["obstacle"], _AT["robot"], _AT["nest"], _AT["pheromone"]
O_HEADING, O_TO_NEST, O_TO_START = _AT["heading"], _AT["to_nest"], _AT["to_start"]
O_LEFT, O_RIGHT, O_LEFT_P, O_RIGHT_P = _AT["left"], _AT["right"], _AT["left_present"], _AT["right_present"]
O_SLOT, O_WAITING, O_ARRIVED = _AT["slot_offset"], _AT["waiting"], _AT["arrived"]
O_NEST_DIR, O_NEST_NEAR, O_LEFT_NEAR, O_RIGHT_NEAR = (
    _AT["nest_dir"],
    _AT["nest_near"],
    _AT["left_near"],
    _AT["right_near"],
)
NO_CLAIM: Final[int] = np.iinfo(np.int64).max
MATE: Final[float] = float(MATE_CELLS)
NOT_MOVER: Final[int] = 255 ^ MOVER
#: ``params`` of :func:`grid_step`, by position
P_CELLS, P_PADDED_WIDTH, P_GROUP_SIZE, P_SLOT_SWAPS, P_CORNER_CUTTING, P_GEODESIC = 0, 1, 2, 3, 4, 5
P_RADIO, P_T_MAX, P_NEXT_RELEASE, P_FIRST_DEADLINE = 6, 7, 8, 9
N_PARAMS: Final[int] = 10
#: ``counters`` of :func:`grid_step`, by position; the swapped robots follow them
C_ARRIVAL_EVENTS, C_RELEASED, C_SWAPS, C_T_MAX, C_NEXT_RELEASE, C_ANY_ARRIVAL = 0, 1, 2, 3, 4, 5
N_COUNTERS: Final[int] = 6
#: ``weights``: progress, collision, formation, arrival, step (``RewardWeights``)
MOORE_OF_ACTION_ARR: Final = np.array(MOORE_OF_ACTION)
MOVE_RC: Final = np.array(MOVES)
MOVE_LENGTHS_ARR: Final = np.array(MOVE_LENGTHS)
#: ``CHANNELS[k, code]``: channel ``k`` (obstacle, robot, nest) of a cell code (``observe.CODE_CHANNELS``)
CHANNELS: Final = np.array(CODE_CHANNELS)


@_jit
def _arrive(b: int, i: int, status: Any, arrival_step: Any, n_arrived: Any, arrived_now: Any, t: Any) -> None:
    """Robot ``i`` of environment ``b`` is on its nest now (``World._arrive``)."""
    status[b, i] = ARRIVED
    arrival_step[b, i] = t[b]
    n_arrived[b] += 1
    arrived_now[b, i] = True


@_jit
def grid_step(
    actions: Any,
    code: Any,
    deposit: Any,
    claims: Any,
    ints: Any,
    status: Any,
    coords: Any,
    neighbour: Any,
    per_env: Any,
    axis: Any,
    frames: Any,
    movers: Any,
    nest_distance: Any,
    lut: Any,
    collisions: Any,
    path_length: Any,
    formation: Any,
    formation_steps: Any,
    remaining: Any,
    max_cycles: Any,
    params: Any,
    weights: Any,
    obs: Any,
    rewards: Any,
    collided: Any,
    arrived_now: Any,
    masks: Any,
    ends: Any,
    counters: Any,
) -> None:
    """One CA step of every environment, scored and observed (see the module docstring).

    State, updated in place: ``ints`` is the world's ``(9, B, N)`` block of per-robot integers
    (``ROBOT_INTS``: position, nest, start, nest_id, release_step, slot, group, heading,
    arrival_step); ``per_env`` its ``(3, B)`` block (t, n_arrived, swap_count); ``movers``
    the ``(4, B, M)`` block of the moving obstacles (track_len, period, phase, wait);
    ``formation`` the ``(B,)`` running sum of the formation deviations.

    Outputs, overwritten whole: ``obs`` ``(B, N, D)``; ``rewards``, ``collided``,
    ``arrived_now`` and ``masks`` ``(B, N)`` (the action masks as bits: bit ``a`` set when
    action ``a`` is allowed, see ``layout.mask_bits``); ``ends`` ``(2, B)`` (truncated, done);
    ``counters`` ``(N_COUNTERS + B * N,)``: the ``C_*`` counters, then the global indices of
    the robots that swapped (the left robot of each pair first, then the right ones).
    """
    n_envs, n = status.shape
    cells, pw, size = params[P_CELLS], params[P_PADDED_WIDTH], params[P_GROUP_SIZE]
    position, nest, start, nest_id = ints[0], ints[1], ints[2], ints[3]
    release_step, slot, group, heading, arrival_step = ints[4], ints[5], ints[6], ints[7], ints[8]
    t, n_arrived, swap_count = per_env[0], per_env[1], per_env[2]
    robot_rc, nest_rc, start_rc = coords[0], coords[1], coords[2]
    counters[:N_COUNTERS] = 0
    collided.reshape(-1)[:] = False
    arrived_now.reshape(-1)[:] = False
    ends.reshape(-1)[:] = False
    truncated, done = ends[0], ends[1]
    move_rc, move_lengths = MOVE_RC, MOVE_LENGTHS_ARR
    moves = np.empty(9, dtype=np.int64)  # flat offset of each action's cell
    beside = np.zeros((9, 2), dtype=np.int64)  # flat offsets of the two cells a diagonal move passes between
    for a in range(9):
        moves[a] = move_rc[a, 0] * pw + move_rc[a, 1]
        if move_rc[a, 0] != 0 and move_rc[a, 1] != 0:
            beside[a, 0], beside[a, 1] = move_rc[a, 0] * pw, move_rc[a, 1]

    # ---- start of the step: who is active, which formation pairs count (scoring)
    was_active = np.zeros((n_envs, n), dtype=np.float64)
    counted = np.zeros((n_envs, n), dtype=np.bool_)
    right0 = np.empty((n_envs, n), dtype=np.int64)
    left0 = np.empty((n_envs, n), dtype=np.int64)
    inv_pairs = np.empty(n_envs, dtype=np.float64)
    has_pairs = np.zeros(n_envs, dtype=np.int64)
    for b in range(n_envs):
        pairs = 0
        for i in range(n):
            if status[b, i] == ACTIVE:
                was_active[b, i] = 1.0
            r = neighbour[b, i, 1]
            if r >= 0:
                s, m = status[b, i], status[b, r]
                counted[b, i] = s != WAITING and m != WAITING and not (s == ARRIVED and m == ARRIVED)
            right0[b, i] = r if r >= 0 else i
            left0[b, i] = neighbour[b, i, 0]  # -1: none
            if counted[b, i]:
                pairs += 1
        inv_pairs[b] = 1.0 / max(pairs, 1)
        has_pairs[b] = 1 if pairs > 0 else 0

    # ---- 1. moves: targets from the state at the start of the step, lower index first
    moved = np.empty(n_envs * n, dtype=np.int64)
    entered = np.empty(n_envs * n, dtype=np.int64)
    k_moved = 0
    corner_cutting = params[P_CORNER_CUTTING] != 0
    for b in range(n_envs):
        for i in range(n):
            a = actions[b, i]
            if a == 0 or status[b, i] != ACTIVE:
                continue
            p = position[b, i]
            target = p + moves[a]
            ok = (code[target] & CLOSED) == 0
            if ok and not corner_cutting and beside[a, 0] != 0:
                if (code[p + beside[a, 0]] & (WALL | MOVER)) != 0 and (code[p + beside[a, 1]] & (WALL | MOVER)) != 0:
                    ok = False
            if ok and claims[target] == NO_CLAIM:
                claims[target] = b * n + i
                moved[k_moved] = b * n + i
                entered[k_moved] = target
                k_moved += 1
            else:
                collided[b, i] = True
    for k in range(k_moved):
        claims[entered[k]] = NO_CLAIM
    for b in range(n_envs):
        t[b] += 1
    t_max = params[P_T_MAX] + 1

    # ---- 2-3. the moves happen, the cells left are marked, robots on their nests arrive
    any_arrival = False
    for k in range(k_moved):
        g = moved[k]
        b, i = g // n, g % n
        a = actions[b, i]
        left_cell = position[b, i]
        code[left_cell] -= ROBOT
        code[entered[k]] += ROBOT
        deposit[left_cell] = t[b]
        position[b, i] = entered[k]
        robot_rc[b, i, 0] += move_rc[a, 0]
        robot_rc[b, i, 1] += move_rc[a, 1]
        heading[b, i] = a
        path_length[b, i] += move_lengths[a]
        if entered[k] == nest[b, i]:
            _arrive(b, i, status, arrival_step, n_arrived, arrived_now, t)
            any_arrival = True
    if any_arrival:
        counters[C_ARRIVAL_EVENTS] += 1

    # ---- 4. formation neighbours that crossed swap slots, nests and slot starts
    swapped = counters[N_COUNTERS:N_COUNTERS]
    if params[P_SLOT_SWAPS] != 0:
        pair_left = np.empty(n_envs * n, dtype=np.int64)
        is_right = np.zeros((n_envs, n), dtype=np.bool_)
        k_pairs = 0
        for b in range(n_envs):
            for i in range(n):
                r = neighbour[b, i, 1]
                if r < 0 or status[b, i] != ACTIVE or status[b, r] != ACTIVE:
                    continue
                proj_i = robot_rc[b, i, 0] * axis[b, 0] + robot_rc[b, i, 1] * axis[b, 1]
                proj_r = robot_rc[b, r, 0] * axis[b, 0] + robot_rc[b, r, 1] * axis[b, 1]
                if proj_i > proj_r:
                    pair_left[k_pairs] = b * n + i
                    is_right[b, r] = True
                    k_pairs += 1
        kept = 0
        for k in range(k_pairs):  # a robot takes part in one swap: drop chained pairs
            g = pair_left[k]
            if not is_right[g // n, g % n]:
                pair_left[kept] = g
                kept += 1
        if kept > 0:
            swapped = counters[N_COUNTERS : N_COUNTERS + 2 * kept]
            relink = np.zeros(n_envs, dtype=np.bool_)
            for k in range(kept):
                g = pair_left[k]
                b, i = g // n, g % n
                c = neighbour[b, i, 1]
                swapped[k] = g
                swapped[kept + k] = b * n + c
                for row in (1, 2, 3, 5):  # nest, start, nest_id, slot
                    v = ints[row, b, i]
                    ints[row, b, i] = ints[row, b, c]
                    ints[row, b, c] = v
                for plane in (1, 2):  # nest_rc, start_rc
                    for d in range(2):
                        v = coords[plane, b, i, d]
                        coords[plane, b, i, d] = coords[plane, b, c, d]
                        coords[plane, b, c, d] = v
                swap_count[b] += 1
                relink[b] = True
            slot_robot = np.empty(n, dtype=np.int64)
            for b in range(n_envs):
                if not relink[b]:
                    continue
                for i in range(n):
                    slot_robot[group[b, i] * size + slot[b, i]] = i
                for i in range(n):
                    cell = group[b, i] * size + slot[b, i]
                    neighbour[b, i, 0] = slot_robot[cell - 1] if slot[b, i] > 0 else -1
                    neighbour[b, i, 1] = slot_robot[cell + 1] if slot[b, i] < size - 1 else -1
            counters[C_SWAPS] = kept
            swap_arrival = False
            for k in range(2 * kept):
                g = swapped[k]
                b, i = g // n, g % n
                if position[b, i] == nest[b, i]:
                    _arrive(b, i, status, arrival_step, n_arrived, arrived_now, t)
                    swap_arrival = True
            if swap_arrival:
                counters[C_ARRIVAL_EVENTS] += 1
                any_arrival = True

    # ---- 5. moving obstacles that are due advance unless that would cover a robot
    track_len, period, phase, wait = movers[0], movers[1], movers[2], movers[3]
    n_movers = track_len.shape[1]
    if n_movers > 0:
        nxt = np.empty((n_envs, n_movers), dtype=np.int64)
        go = np.zeros((n_envs, n_movers), dtype=np.bool_)
        any_go = False
        for b in range(n_envs):
            for m in range(n_movers):
                wait[b, m] += 1
                nxt[b, m] = phase[b, m]
                if wait[b, m] >= period[b, m] and track_len[b, m] > 1:
                    nxt[b, m] = (phase[b, m] + 1) % track_len[b, m]
                    clear = True
                    for f in range(frames.shape[3]):
                        if (code[frames[b, m, nxt[b, m], f]] & ROBOT) != 0:
                            clear = False
                    go[b, m] = clear
                    any_go = any_go or clear
        if any_go:
            for b in range(n_envs):
                for m in range(n_movers):
                    if go[b, m]:
                        for f in range(frames.shape[3]):
                            cell = frames[b, m, phase[b, m], f]
                            code[cell] = code[cell] & NOT_MOVER
                        phase[b, m] = nxt[b, m]
                        wait[b, m] = 0
            for b in range(n_envs):  # repaint all: obstacles may overlap
                for m in range(n_movers):
                    for f in range(frames.shape[3]):
                        code[frames[b, m, phase[b, m], f]] |= MOVER

    # ---- 6. due waiting robots enter their start cells when free, lower index first
    next_release = params[P_NEXT_RELEASE]
    if next_release <= t_max:
        released = False
        for b in range(n_envs):
            for i in range(n):
                if status[b, i] != WAITING or release_step[b, i] > t[b]:
                    continue
                s = start[b, i]
                if (code[s] & (ROBOT | MOVER)) == 0:
                    status[b, i] = ACTIVE
                    position[b, i] = s
                    robot_rc[b, i, 0] = start_rc[b, i, 0]
                    robot_rc[b, i, 1] = start_rc[b, i, 1]
                    code[s] |= ROBOT
                    released = True
        if released:
            counters[C_RELEASED] = 1
        next_release = np.iinfo(np.int64).max
        for b in range(n_envs):
            for i in range(n):
                if status[b, i] == WAITING and release_step[b, i] < next_release:
                    next_release = release_step[b, i]
        if next_release != np.iinfo(np.int64).max and next_release <= t_max:
            next_release = t_max + 1  # a start cell is blocked: try again next step
    counters[C_T_MAX] = params[P_T_MAX] = t_max
    counters[C_NEXT_RELEASE] = params[P_NEXT_RELEASE] = next_release
    counters[C_ANY_ARRIVAL] = 1 if any_arrival else 0

    # ---- 7. rewards and the episode sums (Scoring.score's arithmetic, float32 where it is)
    w_progress, w_collision, w_formation = np.float32(weights[0]), weights[1], weights[2]
    w_arrival, w_step = weights[3], weights[4]
    geodesic = params[P_GEODESIC] != 0
    chebyshev = np.empty((n_envs, n), dtype=np.float32)
    progress = np.empty((n_envs, n), dtype=np.float32)
    for b in range(n_envs):
        for i in range(n):
            if collided[b, i]:
                collisions[b, i] += 1
            cheb = np.float32(max(abs(nest_rc[b, i, 0] - robot_rc[b, i, 0]), abs(nest_rc[b, i, 1] - robot_rc[b, i, 1])))
            chebyshev[b, i] = cheb
            if geodesic:
                now = nest_distance[(b * n + nest_id[b, i]) * cells + position[b, i] - b * cells]
            else:
                now = cheb
            progress[b, i] = remaining[b, i] - now
            remaining[b, i] = now
    for k in range(len(swapped)):  # a new nest is not progress
        g = swapped[k]
        progress[g // n, g % n] = 0.0
    dev = np.empty(n, dtype=np.float64)
    for b in range(n_envs):
        total = 0.0
        for i in range(n):
            dev[i] = np.float64(abs(chebyshev[b, i] - chebyshev[b, right0[b, i]])) * (1.0 if counted[b, i] else 0.0)
            total += dev[i]
        formation[b] += total * inv_pairs[b]
        formation_steps[b] += has_pairs[b]
        for i in range(n):
            left = left0[b, i]
            has_left = 1.0 if left >= 0 else 0.0
            terms = (1 if counted[b, i] else 0) + (1 if left >= 0 and counted[b, left] else 0)
            robot_dev = (dev[i] + dev[left if left >= 0 else i] * has_left) * (1.0 / max(terms, 1))
            reward = np.float64(w_progress * progress[b, i]) - w_collision * (1.0 if collided[b, i] else 0.0)
            reward -= (w_step + w_formation * robot_dev) * was_active[b, i]
            rewards[b, i] = reward
    if any_arrival:
        for b in range(n_envs):
            for i in range(n):
                rewards[b, i] += w_arrival * (1.0 if arrived_now[b, i] else 0.0)
    if t_max >= params[P_FIRST_DEADLINE] or any_arrival:
        for b in range(n_envs):
            all_arrived = n_arrived[b] == n
            truncated[b] = t[b] >= max_cycles[b] and not all_arrived
            done[b] = truncated[b] or all_arrived

    # ---- 8. observations and action masks (Observer.observe, layout.action_masks); every
    # field of every robot is written (the output is not cleared first)
    radio = params[P_RADIO]
    half = (size - 1) / 2.0
    top = lut.shape[0] - 1
    moore = np.empty(9, dtype=np.int64)  # flat offsets of the Moore patch, row-major
    for k in range(9):
        moore[k] = (k // 3 - 1) * pw + (k % 3 - 1)
    for b in range(n_envs):
        now = t[b]
        for i in range(n):
            o = obs[b, i]
            waiting = status[b, i] == WAITING
            if waiting:
                for k in range(O_HEADING):  # the Moore channels: all 0 off the grid
                    o[k] = 0.0
            else:
                p = position[b, i]
                for k in range(9):
                    cell = p + moore[k]
                    c = code[cell]
                    o[O_OBSTACLE + k] = CHANNELS[0, c]
                    o[O_ROBOT + k] = CHANNELS[1, c]
                    o[O_NEST + k] = CHANNELS[2, c]
                    o[O_PHER + k] = lut[min(max(now - np.int64(deposit[cell]), 0), top)]
            o[O_HEADING] = move_rc[heading[b, i], 0]
            o[O_HEADING + 1] = move_rc[heading[b, i], 1]
            r0, c0 = robot_rc[b, i, 0], robot_rc[b, i, 1]
            o[O_TO_NEST] = nest_rc[b, i, 0] - r0
            o[O_TO_NEST + 1] = nest_rc[b, i, 1] - c0
            o[O_TO_START] = start_rc[b, i, 0] - r0
            o[O_TO_START + 1] = start_rc[b, i, 1] - c0
            for side in range(2):
                at = O_LEFT if side == 0 else O_RIGHT
                o[at] = 0.0
                o[at + 1] = 0.0
                o[O_LEFT_P + side] = 0.0
                mate = neighbour[b, i, side]
                if mate < 0 or waiting or status[b, mate] == WAITING:
                    continue
                dr, dc = robot_rc[b, mate, 0] - r0, robot_rc[b, mate, 1] - c0
                if radio >= 0 and max(abs(dr), abs(dc)) > radio:
                    continue
                o[at] = dr
                o[at + 1] = dc
                o[O_LEFT_P + side] = 1.0
            # the size-free fields (observe.size_free_fields: float64, stored as float32)
            dr, dc = nest_rc[b, i, 0] - r0, nest_rc[b, i, 1] - c0
            squared = dr * dr + dc * dc
            o[O_NEST_DIR] = dr / math.sqrt(squared) if squared > 0 else 0.0
            o[O_NEST_DIR + 1] = dc / math.sqrt(squared) if squared > 0 else 0.0
            o[O_NEST_NEAR] = NEAR_CELLS / (NEAR_CELLS + max(abs(dr), abs(dc)))
            for k in range(4):  # left (row, col), right (row, col): clipped, over MATE_CELLS
                v = o[O_LEFT + k]
                o[O_LEFT_NEAR + k] = min(max(v, -MATE), MATE) / MATE
            o[O_SLOT] = slot[b, i] - half
            o[O_WAITING] = 1.0 if waiting else 0.0
            arrived = status[b, i] == ARRIVED
            o[O_ARRIVED] = 1.0 if arrived else 0.0
            bits = 1  # stay is always allowed; a robot waiting or arrived may only stay
            if not waiting and not arrived:
                for a in range(1, 9):
                    k = MOORE_OF_ACTION_ARR[a]
                    if o[O_OBSTACLE + k] + o[O_ROBOT + k] >= 0.5:
                        continue
                    if not corner_cutting and beside[a, 0] != 0:
                        side_a = (k // 3) * 3 + 1  # the cells beside a diagonal move, row-major
                        side_b = 3 + k % 3
                        if o[O_OBSTACLE + side_a] > 0.5 and o[O_OBSTACLE + side_b] > 0.5:
                            continue
                    bits |= 1 << a
            masks[b, i] = bits
