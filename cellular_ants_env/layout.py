"""The observation layout: every field of a robot's observation vector, by name.

An observation is a flat ``float32`` vector. Policies read fields by name through
``ObservationLayout`` (``layout.get(obs, "to_nest")``), never by magic slices. The first 14
fields are exact small integers (or halves, for ``slot_offset``) stored as floats; the last four
(since env v3) are bounded whatever the map's size, for policies that must carry over from
small maps to large ones (the offsets above grow with the map).

| field         | size | meaning                                                                  |
|---------------|------|--------------------------------------------------------------------------|
| obstacle      | 9    | Moore cell (row-major 3x3, index 4 = own cell): 1 obstacle, 2 the frame   |
| robot         | 9    | a robot stands on the Moore cell (index 4 is the robot itself)            |
| nest          | 9    | the Moore cell is a nest cell (of any robot)                              |
| pheromone     | 9    | pheromone level of the Moore cell, 0 (none) .. L                          |
| heading       | 2    | (d_row, d_col) of the robot's last move that happened, (0, 0) before any  |
| to_nest       | 2    | (d_row, d_col) from the robot to its current nest                         |
| to_start      | 2    | (d_row, d_col) from the robot to the start cell of its formation slot     |
| left          | 2    | (d_row, d_col) to the left formation neighbour ("radio"), 0 if absent     |
| right         | 2    | (d_row, d_col) to the right formation neighbour, 0 if absent              |
| left_present  | 1    | 1 when the left neighbour is heard                                        |
| right_present | 1    | 1 when the right neighbour is heard                                       |
| slot_offset   | 1    | formation slot minus the centre slot: < 0 left (west), > 0 right (east)   |
| waiting       | 1    | 1 while the robot waits off-grid for its release (cells are all 0 then)   |
| arrived       | 1    | 1 once the robot is on its nest                                           |
| nest_dir      | 2    | unit vector toward the nest (``to_nest`` over its length), (0, 0) on it   |
| nest_near     | 1    | 8 / (8 + Chebyshev distance to the nest): 1 on it, 0.5 eight cells away   |
| left_near     | 2    | ``left`` clipped to -4..4 cells, over 4: in -1..1, 0 if absent            |
| right_near    | 2    | ``right`` clipped the same way                                            |

A neighbour is present when that slot exists, its robot is on the grid (released) and
within the radio range (and the robot itself is on the grid); otherwise its offset and flag
are 0. While waiting, ``to_nest`` and ``to_start`` are measured from the start cell.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import numpy.typing as npt

from cellular_ants_env.types import MOORE_OF_ACTION

FIELD_SIZES: tuple[tuple[str, int], ...] = (
    ("obstacle", 9),
    ("robot", 9),
    ("nest", 9),
    ("pheromone", 9),
    ("heading", 2),
    ("to_nest", 2),
    ("to_start", 2),
    ("left", 2),
    ("right", 2),
    ("left_present", 1),
    ("right_present", 1),
    ("slot_offset", 1),
    ("waiting", 1),
    ("arrived", 1),
    ("nest_dir", 2),
    ("nest_near", 1),
    ("left_near", 2),
    ("right_near", 2),
)
#: The fields of env v0-v2 (the first 51 values): what a checkpoint trained on them reads.
V2_FIELDS: tuple[tuple[str, int], ...] = FIELD_SIZES[:14]
#: ``nest_near = NEAR_CELLS / (NEAR_CELLS + distance)``; ``left_near`` / ``right_near`` clip at ``MATE_CELLS``.
NEAR_CELLS: float = 8.0
MATE_CELLS: int = 4
#: Diagonal action -> the Moore indices of the two cells beside the move (it passes between them).
DIAGONAL_SIDES: dict[int, tuple[int, int]] = {
    int(a): (int(MOORE_OF_ACTION[a] // 3 * 3 + 1), int(3 + MOORE_OF_ACTION[a] % 3))
    for a in range(1, 9)
    if MOORE_OF_ACTION[a] % 2 == 0 and MOORE_OF_ACTION[a] != 4
}
#: ``MASK_ROWS[bits]``: the read-only ``(9,)`` int8 action mask whose action ``a`` is 1 when bit ``a``
#: of ``bits`` is set (masks as bits: :func:`mask_bits`); 512 shared arrays, one per mask.
MASK_ROWS: tuple[npt.NDArray[np.int8], ...] = tuple(
    np.array([(bits >> a) & 1 for a in range(9)], dtype=np.int8) for bits in range(512)
)
for _row in MASK_ROWS:
    _row.setflags(write=False)
_BIT_VALUES = (1 << np.arange(9)).astype(np.int64)


def mask_bits(masks: npt.NDArray[np.integer]) -> npt.NDArray[np.int64]:
    """``(...,)`` masks ``(..., 9)`` of 0/1 as bit sets (bit ``a`` set: action ``a`` allowed)."""
    return np.asarray(masks, dtype=np.int64) @ _BIT_VALUES


#: Fields that are offsets in cells, bounded by the grid's size.
OFFSET_FIELDS = ("to_nest", "to_start", "left", "right")


@dataclass(frozen=True)
class ObservationLayout:
    """Names, slices and bounds of the observation vector for one grid size.

    Attributes:
        height, width: grid size (bounds of the offsets).
        levels: pheromone levels L.
        group_size: robots per subgroup (bounds of ``slot_offset``).
    """

    height: int
    width: int
    levels: int
    group_size: int
    slices: dict[str, slice] = field(init=False, repr=False, compare=False)
    _blockers: npt.NDArray[np.float32] = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        slices, start = {}, 0
        for name, size in FIELD_SIZES:
            slices[name] = slice(start, start + size)
            start += size
        object.__setattr__(self, "slices", slices)
        # action_masks: move k (1..8) is blocked by the obstacle and robot flags of its cell and by
        # the waiting and arrived flags (all 0/1), so one product of the observations counts them
        blockers = np.zeros((start, 8), dtype=np.float32)
        moves = MOORE_OF_ACTION[1:]
        blockers[slices["obstacle"].start + moves, np.arange(8)] = 1.0
        blockers[slices["robot"].start + moves, np.arange(8)] = 1.0
        blockers[[slices["waiting"].start, slices["arrived"].start], :] = 1.0
        object.__setattr__(self, "_blockers", blockers)

    @property
    def size(self) -> int:
        """Length of the observation vector."""
        return sum(size for _, size in FIELD_SIZES)

    @property
    def names(self) -> tuple[str, ...]:
        return tuple(name for name, _ in FIELD_SIZES)

    def bounds(self) -> tuple[npt.NDArray[np.float32], npt.NDArray[np.float32]]:
        """``(low, high)`` vectors of the observation ``Box``."""
        span = float(max(self.height, self.width) - 1)
        half = (self.group_size - 1) / 2.0
        low = np.zeros(self.size, dtype=np.float32)
        high = np.ones(self.size, dtype=np.float32)
        high[self.slices["obstacle"]] = 2.0  # the frame
        high[self.slices["pheromone"]] = self.levels
        low[self.slices["heading"]] = -1.0
        for name in OFFSET_FIELDS:
            low[self.slices[name]], high[self.slices[name]] = -span, span
        low[self.slices["slot_offset"]], high[self.slices["slot_offset"]] = -half, half
        for name in ("nest_dir", "left_near", "right_near"):
            low[self.slices[name]] = -1.0
        return low, high

    def columns(self, fields: tuple[tuple[str, int], ...] | list[tuple[str, int]]) -> npt.NDArray[np.int64]:
        """Indices into this layout's observation of ``fields`` (``(name, size)`` pairs, e.g. the
        fields a checkpoint was trained on), in their order; a ``ValueError`` names a field this
        layout does not have or has with another size."""
        own = dict(FIELD_SIZES)
        picked: list[int] = []
        for name, size in fields:
            if own.get(name) != size:
                allowed = ", ".join(f"{n} {k}" for n, k in FIELD_SIZES)
                raise ValueError(f"observation field {name!r} of size {size} is not in this layout ({allowed})")
            sl = self.slices[name]
            picked.extend(range(sl.start, sl.stop))
        return np.array(picked, dtype=np.int64)

    def get(self, obs: npt.NDArray[np.float32], name: str) -> npt.NDArray[np.float32]:
        """Field ``name`` of one observation ``(D,)`` or of a batch ``(..., D)``."""
        try:
            return obs[..., self.slices[name]]
        except KeyError:
            raise ValueError(f"unknown observation field {name!r}; fields: {', '.join(self.names)}") from None

    def action_masks(self, obs: npt.NDArray[np.float32], corner_cutting: bool = True) -> npt.NDArray[np.int8]:
        """``(K, 9)`` int8 masks of the actions of observations ``(K, D)``, from what each robot
        sees: 1 where the move would not be refused by an obstacle, the grid's edge or a robot
        seen at the start of the step (a move can still fail when two robots pick the same
        cell); stay (action 0) is always 1; a robot waiting or arrived may only stay. With
        ``corner_cutting=False`` (the env's option) a diagonal move between two obstacle cells
        is masked too."""
        blockers = obs @ self._blockers  # (K, 8): obstacles, robots and idle flags against each move
        masks = np.ones((len(obs), 9), dtype=np.int8)
        np.less(blockers, 0.5, out=masks[:, 1:], casting="unsafe")
        if not corner_cutting:
            patch = obs[:, self.slices["obstacle"]] > 0.5  # (K, 9) row-major 3 x 3
            for action, (a, b) in DIAGONAL_SIDES.items():
                masks[:, action] &= ~(patch[:, a] & patch[:, b])
        return masks


# ---------------------------------------------------------------------------- the global state
#: The planes of the global state (``EnvConfig.state_format="global"``), each ``H * W`` values
#: in row-major order: 1 on an obstacle cell (static or moving), 1 where a robot stands, 1 on a
#: nest cell, the pheromone level 0..L.
STATE_PLANES: tuple[str, ...] = ("obstacle", "robot", "nest", "pheromone")
#: The fields of each robot's row of the global state, in order: its cell (a waiting robot's is
#: its start), its current nest and its slot's start as ``(row, col)``; its last move that
#: happened; the waiting and arrived flags; its slot minus the centre slot; the indices of its
#: left and right formation neighbours (-1: none).
STATE_ROBOT_FIELDS: tuple[tuple[str, int], ...] = (
    ("cell", 2),
    ("nest", 2),
    ("start", 2),
    ("heading", 2),
    ("waiting", 1),
    ("arrived", 1),
    ("slot_offset", 1),
    ("left", 1),
    ("right", 1),
)


@dataclass(frozen=True)
class StateLayout:
    """Names, slices and bounds of the global state vector (``EnvConfig.state_format="global"``).

    The vector is the step count, then the ``STATE_PLANES`` (``H * W`` each), then one row of
    ``STATE_ROBOT_FIELDS`` per robot (``possible_agents`` order): everything a robot's
    observation is made of on the grid backend, so each observation is a function of the state
    and the env's ``radio_range``.

    Attributes:
        height, width: grid size.
        levels: pheromone levels L.
        group_size: robots per subgroup (bounds of ``slot_offset``).
        n_robots: robots in the scenario.
    """

    height: int
    width: int
    levels: int
    group_size: int
    n_robots: int
    #: ``columns[name]``: the slice of robot field ``name`` within a robot's row
    columns: dict[str, slice] = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        columns, start = {}, 0
        for name, size in STATE_ROBOT_FIELDS:
            columns[name] = slice(start, start + size)
            start += size
        object.__setattr__(self, "columns", columns)

    @property
    def robot_size(self) -> int:
        """Values per robot row."""
        return sum(size for _, size in STATE_ROBOT_FIELDS)

    @property
    def planes_start(self) -> int:
        return 1

    @property
    def robots_start(self) -> int:
        return 1 + len(STATE_PLANES) * self.height * self.width

    @property
    def size(self) -> int:
        """Length of the state vector."""
        return self.robots_start + self.n_robots * self.robot_size

    def planes(self, states: npt.NDArray[np.float32]) -> npt.NDArray[np.float32]:
        """The planes of ``states`` (``(..., S)``) as a view ``(..., len(STATE_PLANES), H, W)``."""
        lead = states.shape[:-1]
        return states[..., self.planes_start : self.robots_start].reshape(
            *lead, len(STATE_PLANES), self.height, self.width
        )

    def rows(self, states: npt.NDArray[np.float32]) -> npt.NDArray[np.float32]:
        """The robot rows of ``states`` (``(..., S)``) as a view ``(..., N, robot_size)``."""
        return states[..., self.robots_start :].reshape(*states.shape[:-1], self.n_robots, self.robot_size)

    def plane(self, state: npt.NDArray[np.float32], name: str) -> npt.NDArray[np.float32]:
        """Plane ``name`` of ``state`` as ``(H, W)``."""
        if name not in STATE_PLANES:
            raise ValueError(f"unknown state plane {name!r}; planes: {', '.join(STATE_PLANES)}")
        return self.planes(state)[STATE_PLANES.index(name)]

    def robots(self, state: npt.NDArray[np.float32], name: str) -> npt.NDArray[np.float32]:
        """Field ``name`` of every robot's row of ``state``, ``(N, size)``."""
        if name not in self.columns:
            raise ValueError(f"unknown state robot field {name!r}; fields: {', '.join(self.columns)}")
        return self.rows(state)[:, self.columns[name]]

    def bounds(self, max_steps: int) -> tuple[npt.NDArray[np.float32], npt.NDArray[np.float32]]:
        """``(low, high)`` vectors of the state ``Box`` (``max_steps``: the highest step count)."""
        low = np.zeros(self.size, dtype=np.float32)
        high = np.ones(self.size, dtype=np.float32)
        high[0] = max_steps
        self.planes(high)[STATE_PLANES.index("pheromone")] = self.levels
        rows_low, rows_high, col = self.rows(low), self.rows(high), self.columns
        half = (self.group_size - 1) / 2.0
        for name in ("cell", "nest", "start"):
            rows_high[:, col[name]] = [self.height - 1, self.width - 1]
        rows_low[:, col["heading"]] = -1.0
        rows_low[:, col["slot_offset"]], rows_high[:, col["slot_offset"]] = -half, half
        for name in ("left", "right"):
            rows_low[:, col[name]], rows_high[:, col[name]] = -1.0, self.n_robots - 1
        return low, high
