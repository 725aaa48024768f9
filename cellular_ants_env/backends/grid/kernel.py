"""The grid step as compiled stages (numba) over named state bundles.

Each stage is one small ``@jit`` function named after the part of the numpy path it mirrors,
in the order of :meth:`World.step <cellular_ants_env.core.world.World.step>`:

=================  ==========================================================================
stage              numpy path
=================  ==========================================================================
``begin``          ``Scoring.begin``: who is active, which formation pairs count (step start)
``resolve_moves``  ``World.resolve_moves``: targets, closed cells, corner cutting, claims
``tick``           ``World.begin_step``: the clocks
``move_robots``    ``World._move``: the moves, the trail, arrivals
``swap_crossed``   ``World.swap_crossed``: crossed formation pairs exchange slots and nests
``advance_movers`` ``World.advance_movers``
``release``        ``World.release``
``score``          ``Scoring.score``: rewards, episode sums, episode ends
``observe``        ``Observer.observe``, each robot's action mask (``mask_of``) in the same pass
``action_masks``   ``ObservationLayout.action_masks`` as bits (``mask_of`` over given observations)
=================  ==========================================================================

The state travels in bundles (NamedTuples of the world's and the scoring's arrays, no copies):
:class:`Cells`, :class:`Robots`, :class:`Envs`, :class:`Movers`, :class:`Sums`,
:class:`Params`, with the per-step :class:`StartOfStep` and :class:`Outputs`. :func:`grid_step`
takes the arrays themselves (numba dispatches plain arrays several times faster than tuples),
packs the bundles (:func:`pack`) and runs the stages (:func:`run_stages`). :func:`pack` also
runs as plain Python (``jitable``), so every stage can be called on its own: ``tests/core/test_stages.py``
compares each stage with the numpy path on random scenarios and names the first that differs.

The numpy path stays the readable reference and is what the physics backend steps; results
are the same to the bit (float32 where numpy computes in float32).
"""

from __future__ import annotations

import math
from typing import Any, Final, NamedTuple

import numpy as np

from cellular_ants_env.core.jit import jit, jitable
from cellular_ants_env.core.kernels import NO_CLAIM
from cellular_ants_env.core.observe import CODE_CHANNELS
from cellular_ants_env.core.world import CLOSED, MOVER, NEST_RC, ROBOT, ROBOT_INTS, ROBOT_RC, START_RC, WALL
from cellular_ants_env.layout import DIAGONAL_SIDES, MATE_CELLS, NEAR_CELLS, ObservationLayout
from cellular_ants_env.types import ACTIVE, ARRIVED, MOORE_OF_ACTION, MOVE_LENGTHS, MOVES, WAITING

_AT = {name: sl.start for name, sl in ObservationLayout(1, 1, 1, 1).slices.items()}  # offsets: size-free
O_OBSTACLE, O_ROBOT, O_NEST, O_PHER = _AT["obstacle"], _AT["robot"], _AT["nest"], _AT["pheromone"]
O_HEADING, O_TO_NEST, O_TO_START = _AT["heading"], _AT["to_nest"], _AT["to_start"]
O_LEFT, O_LEFT_P = _AT["left"], _AT["left_present"]
O_SLOT, O_WAITING, O_ARRIVED = _AT["slot_offset"], _AT["waiting"], _AT["arrived"]
O_NEST_DIR, O_NEST_NEAR, O_LEFT_NEAR = _AT["nest_dir"], _AT["nest_near"], _AT["left_near"]
MATE: Final[float] = float(MATE_CELLS)
NOT_MOVER: Final[int] = 255 ^ MOVER
NONE: Final[int] = np.iinfo(np.int64).max
#: ``params`` of :func:`grid_step`, by position (the last three change from step to step)
P_CELLS, P_PADDED_WIDTH, P_GROUP_SIZE, P_SLOT_SWAPS, P_CORNER_CUTTING, P_GEODESIC = 0, 1, 2, 3, 4, 5
P_RADIO, P_T_MAX, P_NEXT_RELEASE, P_FIRST_DEADLINE = 6, 7, 8, 9
N_PARAMS: Final[int] = 10
#: ``counters`` of :func:`grid_step`, by position; the swapped robots follow them
C_ARRIVAL_EVENTS, C_RELEASED, C_SWAPS, C_T_MAX, C_NEXT_RELEASE, C_ANY_ARRIVAL = 0, 1, 2, 3, 4, 5
N_COUNTERS: Final[int] = 6
#: rows of ``World.ints`` by name
I_POSITION, I_NEST, I_START, I_NEST_ID, I_RELEASE, I_SLOT, I_GROUP, I_HEADING, I_ARRIVAL = (
    ROBOT_INTS.index(name)
    for name in ("position", "nest", "start", "nest_id", "release_step", "slot", "group", "heading", "arrival_step")
)
MOVE_RC: Final = np.array(MOVES)
MOVE_LENGTH: Final = np.array(MOVE_LENGTHS)
MOORE_OF: Final = np.array(MOORE_OF_ACTION)
#: ``CHANNELS[k, code]``: channel ``k`` (obstacle, robot, nest) of a cell code (``observe.CODE_CHANNELS``)
CHANNELS: Final = np.array(CODE_CHANNELS)
#: ``PATCH_SIDES[a]``: the Moore indices of the two cells beside diagonal action ``a`` (-1: not diagonal)
PATCH_SIDES: Final = np.array([DIAGONAL_SIDES.get(a, (-1, -1)) for a in range(9)], dtype=np.int64)


def constants_fingerprint() -> str:
    """A hash of every value the compiled stages take from other modules (numba freezes them
    into the code it caches) and of the compile options. numba renews its on-disk cache only
    when this file changes, so :data:`CONSTANTS` holds the hash and a test fails, naming the
    new value, when another module changes one of them: updating it here renews the cache."""
    import hashlib

    from cellular_ants_env.core import jit as options

    parts = [repr(sorted(_AT.items())), repr((MATE, NOT_MOVER, NONE, NO_CLAIM, CLOSED, MOVER, ROBOT, WALL))]
    parts += [repr((ACTIVE, ARRIVED, WAITING, NEAR_CELLS, ROBOT_INTS, ROBOT_RC, NEST_RC, START_RC))]
    parts += [a.tobytes().hex() for a in (MOVE_RC, MOVE_LENGTH, MOORE_OF, CHANNELS, PATCH_SIDES)]
    parts.append(repr(options.OPTIONS))
    return hashlib.sha256("|".join(parts).encode()).hexdigest()[:16]


#: :func:`constants_fingerprint` when this file was last written (see there).
CONSTANTS: Final = "b7114d36fa9bd67b"


class Cells(NamedTuple):
    """Per padded cell of every environment, by global flat index (``World.code`` etc.)."""

    code: Any  # (C,) uint8 bit set
    deposit: Any  # (C,) int32 step of the last pheromone mark
    claims: Any  # (C,) int64 move claims, NO_CLAIM between steps


class Robots(NamedTuple):
    """Per robot ``(B, N)``: the rows of ``World.ints``, the status, the coordinates, the links."""

    position: Any
    nest: Any
    start: Any
    nest_id: Any
    release_step: Any
    slot: Any
    group: Any
    heading: Any
    arrival_step: Any
    status: Any  # int8
    robot_rc: Any  # (B, N, 2), as nest_rc and start_rc
    nest_rc: Any
    start_rc: Any
    neighbour: Any  # (B, N, 2) left and right formation neighbour, -1


class Envs(NamedTuple):
    """Per environment ``(B,)``, and each robot's formation axis."""

    t: Any
    n_arrived: Any
    swap_count: Any
    axis: Any  # (B, N, 2) unit step of each robot's formation axis (its group's)


class Movers(NamedTuple):
    """The moving obstacles ``(B, M)`` and their footprints (``World.movers``)."""

    frames: Any  # (B, M, T, F) global flat cells
    track_len: Any
    period: Any
    phase: Any
    wait: Any


class Sums(NamedTuple):
    """The episode's running sums (``Scoring``)."""

    collisions: Any  # (B, N) int64
    path_length: Any  # (B, N) float64
    formation: Any  # (B,) float64
    formation_steps: Any  # (B,) int64
    remaining: Any  # (B, N) float32 distance behind the progress reward
    max_cycles: Any  # (B,)


class Params(NamedTuple):
    """What stays fixed over a step: options, flat offsets and tables."""

    cells: int  # padded cells per environment
    group_size: int
    slot_swaps: bool
    corner_cutting: bool
    geodesic: bool
    radio: int  # -1: unlimited
    moves: Any  # (9,) flat offset of each action's cell
    beside: Any  # (9, 2) flat offsets of the cells a diagonal move passes between (0: not diagonal)
    moore: Any  # (9,) flat offsets of the Moore patch, row-major
    nest_distance: Any  # (B * N * cells,) geodesic steps to each nest id, or a dummy
    lut: Any  # (levels * period + 1,) float32 pheromone level by age
    weights: Any  # (5,) progress, collision, formation, arrival, step (RewardWeights)
    clock: Any  # (N_PARAMS,) int64: the P_T_MAX, P_NEXT_RELEASE and P_FIRST_DEADLINE entries change


class StartOfStep(NamedTuple):
    """Taken before anything moves (``Scoring.begin``): who scores and which pairs count."""

    was_active: Any  # (B, N) float64
    counted: Any  # (B, N) bool: the pair (i, right neighbour of i) counts
    right: Any  # (B, N) right neighbour, or i itself
    left: Any  # (B, N) left neighbour, -1
    inv_pairs: Any  # (B,) 1 / max(counted pairs, 1)
    has_pairs: Any  # (B,) 1 when any pair counts


class Outputs(NamedTuple):
    """Overwritten whole by a step."""

    obs: Any  # (B, N, D) float32
    rewards: Any  # (B, N) float64
    collided: Any  # (B, N) bool
    arrived_now: Any  # (B, N) bool
    masks: Any  # (B, N) int64 action masks as bits (layout.mask_bits)
    truncated: Any  # (B,) bool
    done: Any  # (B,) bool


# ---------------------------------------------------------------------- rules used by several stages
@jit
def squeezed_between(code: Any, p: int, a: int, beside: Any) -> bool:
    """Corner cutting on cell codes: diagonal move ``a`` from flat cell ``p`` passes between two
    cells a body cannot cross (a wall or a moving obstacle on both sides)."""
    if beside[a, 0] == 0:
        return False
    return (code[p + beside[a, 0]] & (WALL | MOVER)) != 0 and (code[p + beside[a, 1]] & (WALL | MOVER)) != 0


@jit
def squeezed_in_view(o: Any, a: int) -> bool:
    """Corner cutting on an observation ``o``: both cells beside diagonal action ``a`` are seen as obstacles."""
    side_a, side_b = PATCH_SIDES[a, 0], PATCH_SIDES[a, 1]
    return side_a >= 0 and o[O_OBSTACLE + side_a] > 0.5 and o[O_OBSTACLE + side_b] > 0.5


@jit
def arrive(b: int, i: int, robots: Robots, envs: Envs, arrived_now: Any) -> None:
    """Robot ``i`` of environment ``b`` is on its nest now (``World._arrive``)."""
    robots.status[b, i] = ARRIVED
    robots.arrival_step[b, i] = envs.t[b]
    envs.n_arrived[b] += 1
    arrived_now[b, i] = True


# ---------------------------------------------------------------------- the stages, in step order
@jit
def begin(robots: Robots, start: StartOfStep) -> None:
    """Who is active and which formation pairs count, before anything moves."""
    status, neighbour = robots.status, robots.neighbour
    n_envs, n = status.shape
    for b in range(n_envs):
        pairs = 0
        for i in range(n):
            start.was_active[b, i] = 1.0 if status[b, i] == ACTIVE else 0.0
            r = neighbour[b, i, 1]
            counted = False
            if r >= 0:
                me, mate = status[b, i], status[b, r]
                counted = me != WAITING and mate != WAITING and not (me == ARRIVED and mate == ARRIVED)
            start.counted[b, i] = counted
            start.right[b, i] = r if r >= 0 else i
            start.left[b, i] = neighbour[b, i, 0]
            pairs += 1 if counted else 0
        start.inv_pairs[b] = 1.0 / max(pairs, 1)
        start.has_pairs[b] = 1 if pairs > 0 else 0


@jit
def resolve_moves(
    actions: Any, cells: Cells, robots: Robots, params: Params, moved: Any, entered: Any, collided: Any
) -> int:
    """Which robots move, from the state at the start of the step: a move into a closed cell
    (or between two obstacles without corner cutting) or into a cell a robot of lower global
    index claimed first collides. Fills ``moved`` / ``entered`` and returns their count."""
    n_envs, n = robots.status.shape
    code, claims = cells.code, cells.claims
    k = 0
    for b in range(n_envs):
        for i in range(n):
            a = actions[b, i]
            if a == 0 or robots.status[b, i] != ACTIVE:
                continue
            p = robots.position[b, i]
            target = p + params.moves[a]
            ok = (code[target] & CLOSED) == 0
            if ok and not params.corner_cutting and squeezed_between(code, p, a, params.beside):
                ok = False
            if ok and claims[target] == NO_CLAIM:
                claims[target] = b * n + i
                moved[k] = b * n + i
                entered[k] = target
                k += 1
            else:
                collided[b, i] = True
    for j in range(k):
        claims[entered[j]] = NO_CLAIM
    return k


@jit
def tick(envs: Envs, params: Params) -> None:
    """Every environment's clock and the batch's ``t_max`` advance by one step."""
    for b in range(envs.t.shape[0]):
        envs.t[b] += 1
    params.clock[P_T_MAX] += 1


@jit
def move_robots(
    actions: Any, k: int, moved: Any, entered: Any, cells: Cells, robots: Robots, envs: Envs, sums: Sums, out: Outputs
) -> bool:
    """The ``k`` moves happen: cells left are marked with pheromone, robots on their nests
    arrive. Returns whether any robot arrived."""
    n = robots.status.shape[1]
    any_arrival = False
    for j in range(k):
        g = moved[j]
        b, i = g // n, g % n
        a = actions[b, i]
        left_cell = robots.position[b, i]
        cells.code[left_cell] -= ROBOT
        cells.code[entered[j]] += ROBOT
        cells.deposit[left_cell] = envs.t[b]
        robots.position[b, i] = entered[j]
        robots.robot_rc[b, i, 0] += MOVE_RC[a, 0]
        robots.robot_rc[b, i, 1] += MOVE_RC[a, 1]
        robots.heading[b, i] = a
        sums.path_length[b, i] += MOVE_LENGTH[a]
        if entered[j] == robots.nest[b, i]:
            arrive(b, i, robots, envs, out.arrived_now)
            any_arrival = True
    return any_arrival


@jit
def crossed_pairs(robots: Robots, envs: Envs, pair_left: Any) -> int:
    """The left robots (global indices) of active formation pairs whose left robot stands
    strictly beyond its right neighbour along the axis, a robot in at most one pair (chained
    pairs dropped: they wait for a later step). Fills ``pair_left``; returns the count."""
    n_envs, n = robots.status.shape
    rc, axis, status = robots.robot_rc, envs.axis, robots.status
    is_right = np.zeros((n_envs, n), dtype=np.bool_)
    k = 0
    for b in range(n_envs):
        for i in range(n):
            r = robots.neighbour[b, i, 1]
            if r < 0 or status[b, i] != ACTIVE or status[b, r] != ACTIVE:
                continue
            a0, a1 = axis[b, i, 0], axis[b, i, 1]  # a formation pair is one group: one axis
            if rc[b, i, 0] * a0 + rc[b, i, 1] * a1 > rc[b, r, 0] * a0 + rc[b, r, 1] * a1:
                pair_left[k] = b * n + i
                is_right[b, r] = True
                k += 1
    kept = 0
    for j in range(k):
        g = pair_left[j]
        if not is_right[g // n, g % n]:
            pair_left[kept] = g
            kept += 1
    return kept


@jit
def exchange(robots: Robots, b: int, i: int, c: int) -> None:
    """Robots ``i`` and ``c`` of environment ``b`` exchange slots, nests and slot starts."""
    for arr in (robots.nest, robots.start, robots.nest_id, robots.slot):
        arr[b, i], arr[b, c] = arr[b, c], arr[b, i]
    for pts in (robots.nest_rc, robots.start_rc):
        for d in range(2):
            pts[b, i, d], pts[b, c, d] = pts[b, c, d], pts[b, i, d]


@jit
def relink(robots: Robots, b: int, size: int) -> None:
    """Environment ``b``'s formation neighbours from the slots (after a swap)."""
    n = robots.status.shape[1]
    slot_robot = np.empty(n, dtype=np.int64)
    for i in range(n):
        slot_robot[robots.group[b, i] * size + robots.slot[b, i]] = i
    for i in range(n):
        cell = robots.group[b, i] * size + robots.slot[b, i]
        robots.neighbour[b, i, 0] = slot_robot[cell - 1] if robots.slot[b, i] > 0 else -1
        robots.neighbour[b, i, 1] = slot_robot[cell + 1] if robots.slot[b, i] < size - 1 else -1


@jit
def swap_crossed(robots: Robots, envs: Envs, params: Params, swapped: Any) -> int:
    """Crossed formation pairs exchange slots, nests and slot starts; a robot now on its new
    nest arrives. ``swapped`` gets the global indices (the left robots, then the right ones);
    returns the number of pairs."""
    n_envs, n = robots.status.shape
    pair_left = np.empty(n_envs * n, dtype=np.int64)
    kept = crossed_pairs(robots, envs, pair_left)
    if kept == 0:
        return 0
    touched = np.zeros(n_envs, dtype=np.bool_)
    for j in range(kept):
        g = pair_left[j]
        b, i = g // n, g % n
        c = robots.neighbour[b, i, 1]
        swapped[j] = g
        swapped[kept + j] = b * n + c
        exchange(robots, b, i, c)
        envs.swap_count[b] += 1
        touched[b] = True
    for b in range(n_envs):
        if touched[b]:
            relink(robots, b, params.group_size)
    return kept


@jit
def arrive_swapped(robots: Robots, envs: Envs, swapped: Any, out: Outputs) -> bool:
    """Robots of a swap that stand on their new nest arrive; returns whether any did."""
    n = robots.status.shape[1]
    any_arrival = False
    for j in range(swapped.shape[0]):
        g = swapped[j]
        b, i = g // n, g % n
        if robots.position[b, i] == robots.nest[b, i]:
            arrive(b, i, robots, envs, out.arrived_now)
            any_arrival = True
    return any_arrival


@jit
def advance_movers(cells: Cells, movers: Movers) -> None:
    """Moving obstacles that are due advance one track position unless that would cover a robot."""
    code, frames = cells.code, movers.frames
    n_envs, n_movers = movers.track_len.shape
    if n_movers == 0:
        return
    nxt = movers.phase.copy()
    go = np.zeros((n_envs, n_movers), dtype=np.bool_)
    for b in range(n_envs):
        for m in range(n_movers):
            movers.wait[b, m] += 1
            if movers.wait[b, m] >= movers.period[b, m] and movers.track_len[b, m] > 1:
                nxt[b, m] = (movers.phase[b, m] + 1) % movers.track_len[b, m]
                go[b, m] = True
                for f in range(frames.shape[3]):
                    if (code[frames[b, m, nxt[b, m], f]] & ROBOT) != 0:
                        go[b, m] = False
    if not go.any():
        return
    for b in range(n_envs):
        for m in range(n_movers):
            if go[b, m]:
                for f in range(frames.shape[3]):
                    code[frames[b, m, movers.phase[b, m], f]] &= NOT_MOVER
                movers.phase[b, m] = nxt[b, m]
                movers.wait[b, m] = 0
    for b in range(n_envs):  # repaint all: obstacles may overlap
        for m in range(n_movers):
            for f in range(frames.shape[3]):
                code[frames[b, m, movers.phase[b, m], f]] |= MOVER


@jit
def release(cells: Cells, robots: Robots, envs: Envs, params: Params) -> bool:
    """Due waiting robots enter their start cells when free, lower index first; the next
    release step is scheduled. Returns whether any robot was released."""
    clock = params.clock
    t_max = clock[P_T_MAX]
    if clock[P_NEXT_RELEASE] > t_max:
        return False
    n_envs, n = robots.status.shape
    released = False
    next_release = NONE
    for b in range(n_envs):
        for i in range(n):
            if robots.status[b, i] != WAITING:
                continue
            s = robots.start[b, i]
            if robots.release_step[b, i] <= envs.t[b] and (cells.code[s] & (ROBOT | MOVER)) == 0:
                robots.status[b, i] = ACTIVE
                robots.position[b, i] = s
                robots.robot_rc[b, i, 0] = robots.start_rc[b, i, 0]
                robots.robot_rc[b, i, 1] = robots.start_rc[b, i, 1]
                cells.code[s] |= ROBOT
                released = True
            else:
                next_release = min(next_release, robots.release_step[b, i])
    if next_release != NONE and next_release <= t_max:
        next_release = t_max + 1  # a start cell is blocked: try again next step
    clock[P_NEXT_RELEASE] = next_release
    return released


@jit
def progress(robots: Robots, sums: Sums, params: Params, swapped: Any, chebyshev: Any, gained: Any) -> None:
    """Each robot's Chebyshev distance to its nest now, and the distance gained this step
    (geodesic or Chebyshev; 0 for a robot whose nest a swap changed)."""
    n_envs, n = robots.status.shape
    rc, nest_rc = robots.robot_rc, robots.nest_rc
    for b in range(n_envs):
        for i in range(n):
            cheb = np.float32(max(abs(nest_rc[b, i, 0] - rc[b, i, 0]), abs(nest_rc[b, i, 1] - rc[b, i, 1])))
            chebyshev[b, i] = cheb
            now = cheb
            if params.geodesic:  # the field of nest id k of env b starts at (b * N + k) * cells
                field = (b * n + robots.nest_id[b, i]) * params.cells - b * params.cells
                now = params.nest_distance[field + robots.position[b, i]]
            gained[b, i] = sums.remaining[b, i] - now
            sums.remaining[b, i] = now
    for j in range(swapped.shape[0]):  # a new nest is not progress
        gained[swapped[j] // n, swapped[j] % n] = 0.0


@jit
def score(
    robots: Robots,
    envs: Envs,
    sums: Sums,
    params: Params,
    start: StartOfStep,
    swapped: Any,
    any_arrival: bool,
    out: Outputs,
) -> None:
    """Rewards, the episode sums and the episode ends (``Scoring.score``'s arithmetic)."""
    n_envs, n = robots.status.shape
    w = params.weights
    chebyshev = np.empty((n_envs, n), dtype=np.float32)
    gained = np.empty((n_envs, n), dtype=np.float32)
    progress(robots, sums, params, swapped, chebyshev, gained)
    dev = np.empty(n, dtype=np.float64)
    for b in range(n_envs):
        total = 0.0
        for i in range(n):
            sums.collisions[b, i] += 1 if out.collided[b, i] else 0
            gap = np.float64(abs(chebyshev[b, i] - chebyshev[b, start.right[b, i]]))
            dev[i] = gap * (1.0 if start.counted[b, i] else 0.0)
            total += dev[i]
        sums.formation[b] += total * start.inv_pairs[b]
        sums.formation_steps[b] += start.has_pairs[b]
        for i in range(n):
            left = start.left[b, i]
            terms = (1 if start.counted[b, i] else 0) + (1 if left >= 0 and start.counted[b, left] else 0)
            has_left = 1.0 if left >= 0 else 0.0
            robot_dev = (dev[i] + dev[left if left >= 0 else i] * has_left) * (1.0 / max(terms, 1))
            reward = np.float64(np.float32(w[0]) * gained[b, i]) - w[1] * (1.0 if out.collided[b, i] else 0.0)
            reward -= (w[4] + w[2] * robot_dev) * start.was_active[b, i]
            if any_arrival:  # added to every robot, as the numpy path adds the arrival mask
                reward += w[3] * (1.0 if out.arrived_now[b, i] else 0.0)
            out.rewards[b, i] = reward
    if params.clock[P_T_MAX] >= params.clock[P_FIRST_DEADLINE] or any_arrival:
        for b in range(n_envs):
            all_arrived = envs.n_arrived[b] == n
            out.truncated[b] = envs.t[b] >= sums.max_cycles[b] and not all_arrived
            out.done[b] = out.truncated[b] or all_arrived


@jit
def observe_cells(o: Any, cells: Cells, p: int, now: int, params: Params) -> None:
    """The four Moore channels of observation ``o`` around flat cell ``p`` at step ``now``."""
    lut = params.lut
    top = lut.shape[0] - 1
    for k in range(9):
        cell = p + params.moore[k]
        c = cells.code[cell]
        o[O_OBSTACLE + k] = CHANNELS[0, c]
        o[O_ROBOT + k] = CHANNELS[1, c]
        o[O_NEST + k] = CHANNELS[2, c]
        o[O_PHER + k] = lut[min(max(now - np.int64(cells.deposit[cell]), 0), top)]


@jit
def observe_points(o: Any, robots: Robots, b: int, i: int, radio: int) -> None:
    """Heading, the offsets to the nest, the start and the neighbours heard, and the size-free fields."""
    heading = robots.heading[b, i]
    o[O_HEADING], o[O_HEADING + 1] = MOVE_RC[heading, 0], MOVE_RC[heading, 1]
    r0, c0 = robots.robot_rc[b, i, 0], robots.robot_rc[b, i, 1]
    dr, dc = robots.nest_rc[b, i, 0] - r0, robots.nest_rc[b, i, 1] - c0
    o[O_TO_NEST], o[O_TO_NEST + 1] = dr, dc
    o[O_TO_START], o[O_TO_START + 1] = robots.start_rc[b, i, 0] - r0, robots.start_rc[b, i, 1] - c0
    waiting = robots.status[b, i] == WAITING
    for side in range(2):
        at = O_LEFT + 2 * side
        o[at], o[at + 1], o[O_LEFT_P + side] = 0.0, 0.0, 0.0
        mate = robots.neighbour[b, i, side]
        if mate < 0 or waiting or robots.status[b, mate] == WAITING:
            continue
        mr, mc = robots.robot_rc[b, mate, 0] - r0, robots.robot_rc[b, mate, 1] - c0
        if radio >= 0 and max(abs(mr), abs(mc)) > radio:
            continue
        o[at], o[at + 1], o[O_LEFT_P + side] = mr, mc, 1.0
    squared = dr * dr + dc * dc  # the size-free fields (observe.size_free_fields: float64, stored as float32)
    o[O_NEST_DIR] = dr / math.sqrt(squared) if squared > 0 else 0.0
    o[O_NEST_DIR + 1] = dc / math.sqrt(squared) if squared > 0 else 0.0
    o[O_NEST_NEAR] = NEAR_CELLS / (NEAR_CELLS + max(abs(dr), abs(dc)))
    for k in range(4):  # left (row, col), right (row, col): clipped, over MATE_CELLS
        o[O_LEFT_NEAR + k] = min(max(o[O_LEFT + k], -MATE), MATE) / MATE


@jit
def observe(cells: Cells, robots: Robots, envs: Envs, params: Params, obs: Any, masks: Any) -> None:
    """Every robot's observation (``Observer.observe``; every field is written) and its action
    mask (:func:`mask_of`, in the same pass: the observation is at hand)."""
    n_envs, n = robots.status.shape
    half = (params.group_size - 1) / 2.0
    for b in range(n_envs):
        for i in range(n):
            o = obs[b, i]
            status = robots.status[b, i]
            if status == WAITING:
                for k in range(O_HEADING):  # the Moore channels: all 0 off the grid
                    o[k] = 0.0
            else:
                observe_cells(o, cells, robots.position[b, i], envs.t[b], params)
            observe_points(o, robots, b, i, params.radio)
            o[O_SLOT] = robots.slot[b, i] - half
            o[O_WAITING] = 1.0 if status == WAITING else 0.0
            o[O_ARRIVED] = 1.0 if status == ARRIVED else 0.0
            masks[b, i] = mask_of(o, params.corner_cutting)


@jit
def mask_of(o: Any, corner_cutting: bool) -> int:
    """The action mask of observation ``o`` as bits (``ObservationLayout.action_masks``): stay
    always; a move unless its cell is seen closed (or squeezed, without corner cutting); a
    robot waiting or arrived may only stay."""
    bits = 1
    if o[O_WAITING] < 0.5 and o[O_ARRIVED] < 0.5:
        for a in range(1, 9):
            k = MOORE_OF[a]
            if o[O_OBSTACLE + k] + o[O_ROBOT + k] >= 0.5:
                continue
            if not corner_cutting and squeezed_in_view(o, a):
                continue
            bits |= 1 << a
    return bits


@jit
def action_masks(obs: Any, params: Params, masks: Any) -> None:
    """The action masks of observations ``obs`` as bits (:func:`mask_of`; ``observe`` writes
    them in its own pass, this is the stage on its own)."""
    n_envs, n = masks.shape
    for b in range(n_envs):
        for i in range(n):
            masks[b, i] = mask_of(obs[b, i], params.corner_cutting)


# ---------------------------------------------------------------------- one whole step
@jit
def run_stages(
    actions: Any, cells: Cells, robots: Robots, envs: Envs, movers: Movers, sums: Sums, params: Params,
    out: Outputs, counters: Any,
) -> None:  # fmt: skip
    """The stages of one step in order; the ``C_*`` counters and the swapped robots go to ``counters``."""
    n_envs, n = robots.status.shape
    counters[:N_COUNTERS] = 0
    out.collided[:] = False
    out.arrived_now[:] = False
    out.truncated[:] = False
    out.done[:] = False
    start = StartOfStep(
        np.empty((n_envs, n), dtype=np.float64), np.empty((n_envs, n), dtype=np.bool_),
        np.empty((n_envs, n), dtype=np.int64), np.empty((n_envs, n), dtype=np.int64),
        np.empty(n_envs, dtype=np.float64), np.empty(n_envs, dtype=np.int64),
    )  # fmt: skip
    begin(robots, start)
    moved = np.empty(n_envs * n, dtype=np.int64)
    entered = np.empty(n_envs * n, dtype=np.int64)
    k = resolve_moves(actions, cells, robots, params, moved, entered, out.collided)
    tick(envs, params)
    any_arrival = move_robots(actions, k, moved, entered, cells, robots, envs, sums, out)
    counters[C_ARRIVAL_EVENTS] += 1 if any_arrival else 0
    swaps = swap_crossed(robots, envs, params, counters[N_COUNTERS:]) if params.slot_swaps else 0
    swapped = counters[N_COUNTERS : N_COUNTERS + 2 * swaps]
    counters[C_SWAPS] = swaps
    if swaps > 0 and arrive_swapped(robots, envs, swapped, out):
        counters[C_ARRIVAL_EVENTS] += 1
        any_arrival = True
    advance_movers(cells, movers)
    counters[C_RELEASED] = 1 if release(cells, robots, envs, params) else 0
    counters[C_T_MAX] = params.clock[P_T_MAX]
    counters[C_NEXT_RELEASE] = params.clock[P_NEXT_RELEASE]
    counters[C_ANY_ARRIVAL] = 1 if any_arrival else 0
    score(robots, envs, sums, params, start, swapped, any_arrival, out)
    observe(cells, robots, envs, params, out.obs, out.masks)  # and the action masks


@jitable
def make_params(clock: Any, nest_distance: Any, lut: Any, weights: Any) -> Params:
    """:class:`Params` from the ``params`` array of :func:`grid_step` and the tables."""
    width = clock[P_PADDED_WIDTH]
    moves = np.empty(9, dtype=np.int64)
    beside = np.zeros((9, 2), dtype=np.int64)
    moore = np.empty(9, dtype=np.int64)
    for a in range(9):
        moves[a] = MOVE_RC[a, 0] * width + MOVE_RC[a, 1]
        if MOVE_RC[a, 0] != 0 and MOVE_RC[a, 1] != 0:
            beside[a, 0], beside[a, 1] = MOVE_RC[a, 0] * width, MOVE_RC[a, 1]
        moore[a] = (a // 3 - 1) * width + (a % 3 - 1)
    return Params(
        clock[P_CELLS], clock[P_GROUP_SIZE], clock[P_SLOT_SWAPS] != 0, clock[P_CORNER_CUTTING] != 0,
        clock[P_GEODESIC] != 0, clock[P_RADIO], moves, beside, moore, nest_distance, lut, weights, clock,
    )  # fmt: skip


@jitable
def pack(
    code: Any, deposit: Any, claims: Any, ints: Any, status: Any, coords: Any, neighbour: Any, per_env: Any,
    axis: Any, frames: Any, movers: Any, nest_distance: Any, lut: Any, collisions: Any, path_length: Any,
    formation: Any, formation_steps: Any, remaining: Any, max_cycles: Any, params: Any, weights: Any,
) -> tuple[Cells, Robots, Envs, Movers, Sums, Params]:  # fmt: skip
    """The bundles over the world's and the scoring's arrays (``GridBackend._kernel_state``'s
    order; views, no copies): ``ints`` is ``World.ints``, ``per_env`` ``World.per_env``,
    ``movers`` ``MovingSet.block``, ``params`` the ``P_*`` integers."""
    robots = Robots(
        ints[I_POSITION], ints[I_NEST], ints[I_START], ints[I_NEST_ID], ints[I_RELEASE], ints[I_SLOT],
        ints[I_GROUP], ints[I_HEADING], ints[I_ARRIVAL], status, coords[ROBOT_RC], coords[NEST_RC],
        coords[START_RC], neighbour,
    )  # fmt: skip
    return (
        Cells(code, deposit, claims),
        robots,
        Envs(per_env[0], per_env[1], per_env[2], axis),
        Movers(frames, movers[0], movers[1], movers[2], movers[3]),
        Sums(collisions, path_length, formation, formation_steps, remaining, max_cycles),
        make_params(params, nest_distance, lut, weights),
    )


@jit
def grid_step(
    actions: Any, code: Any, deposit: Any, claims: Any, ints: Any, status: Any, coords: Any, neighbour: Any,
    per_env: Any, axis: Any, frames: Any, movers: Any, nest_distance: Any, lut: Any, collisions: Any,
    path_length: Any, formation: Any, formation_steps: Any, remaining: Any, max_cycles: Any, params: Any,
    weights: Any, obs: Any, rewards: Any, collided: Any, arrived_now: Any, masks: Any, ends: Any, counters: Any,
) -> None:  # fmt: skip
    """One step of every environment, scored and observed, from the world's and the scoring's
    arrays (:func:`pack`'s, then the outputs; numba dispatches plain arrays several times
    faster than tuples of them).

    State is updated in place; ``obs``, ``rewards``, ``collided``, ``arrived_now``, ``masks``
    and ``ends`` (truncated, done) are overwritten whole; ``counters`` gets the ``C_*``
    counters, then the global indices of the robots that swapped.
    """
    cells, robots, envs, moving, sums, p = pack(
        code, deposit, claims, ints, status, coords, neighbour, per_env, axis, frames, movers, nest_distance,
        lut, collisions, path_length, formation, formation_steps, remaining, max_cycles, params, weights,
    )  # fmt: skip
    out = Outputs(obs, rewards, collided, arrived_now, masks, ends[0], ends[1])
    run_stages(actions, cells, robots, envs, moving, sums, p, out, counters)


__all__ = [
    "Cells",
    "Envs",
    "Movers",
    "Outputs",
    "Params",
    "Robots",
    "StartOfStep",
    "Sums",
    "grid_step",
    "pack",
    "run_stages",
]
