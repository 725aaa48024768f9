"""The PettingZoo ``ParallelEnv`` of cellular robotic ants, over any registered backend."""

from __future__ import annotations

from collections.abc import Iterable
from functools import cached_property
from typing import TYPE_CHECKING, Any, ClassVar

import numpy as np
import numpy.typing as npt
from gymnasium import spaces
from pettingzoo import ParallelEnv

from cellular_ants_env.backends import BACKEND_NAMES, Backend, RobotFacts, make_backend
from cellular_ants_env.core.formation import group_deviation, remaining_distance
from cellular_ants_env.core.scenario import MAX_STEPS, Scenario
from cellular_ants_env.core.world import check_compatible
from cellular_ants_env.env.setup import ScenarioSource, parse_options
from cellular_ants_env.errors import check_choice
from cellular_ants_env.layout import MASK_ROWS, ObservationLayout, mask_bits
from cellular_ants_env.types import ACTION_NAMES, ARRIVED, N_ACTIONS, WAITING, paper_cell_codes

if TYPE_CHECKING:
    from cellular_ants_env.core.world import World

RENDER_MODES = ("rgb_array", "ansi", "human")
ActionDict = dict[str, Any]


class CellularAntsEnv(ParallelEnv):
    """Cellular robotic ants crossing an unknown area in formation.

    **Spec card** (version ``v4``, the registered ids' ``-v4``)

    * *Description*: ``n_groups`` subgroups of robots in a straight-line formation cross a
      grid with static and moving obstacles to their nests. Each robot sees its Moore
      neighbourhood (3x3) and what it knows locally; robots lay pheromone on the cells they
      leave, which evaporates one level every ``evaporation_period`` steps (Ioannidis,
      Sirakoulis and Andreadis, 2015).
    * *Agents*: ``robot_0 .. robot_{n-1}``, all present from reset. Robot ``i`` is slot
      ``i % group_size`` (left to right) of group ``i // group_size``. A robot of a later group
      waits off-grid until released (observation field ``waiting`` = 1; its action is
      ignored). A robot on its nest stays there as an occupied cell; with ``on_arrival="stay"``
      (the default) it also stays in ``env.agents`` until the episode ends, as an absorbing
      agent (``arrived`` = 1, reward 0, action ignored); with ``on_arrival="leave"`` it
      terminates and leaves ``env.agents`` on the step it arrives.
    * *Actions*: ``Discrete(9)``: 0 stay, 1 N, 2 NE, 3 E, 4 SE, 5 S, 6 SW, 7 W, 8 NW
      (``cellular_ants_env.MOVES``). A move into an obstacle, the frame, a cell a robot
      occupied at the start of the step, or a cell a lower-index robot also moves into does
      not happen and counts as a collision for that robot (robots that would swap cells both
      collide). Give an action for every agent of ``env.agents``; an action for a robot that
      has left the episode is accepted and ignored; any integer type is taken; an unknown
      agent, or a value that is not an integer in 0..8 (a bool, a float), is a ``ValueError``.
    * *Observations*: ``Box`` of ``float32``, fields listed by ``ObservationLayout``
      (``env.layout``): the Moore cells' obstacle, robot, pheromone-level and nest channels,
      heading, offset to the nest, offset from the slot's start, slot offset from the centre,
      the two formation neighbours' offsets (radio), waiting and arrived flags, and four fields
      that do not grow with the map (direction and nearness of the nest, the neighbours'
      offsets clipped to 4 cells).
    * *Rewards*: per robot, ``RewardWeights``: progress in geodesic steps toward its nest,
      collision penalty, formation penalty, arrival bonus, step cost.
    * *Termination*: with ``on_arrival="stay"`` every agent is terminated on the step the
      last robot reaches its nest, or every agent is truncated at ``max_cycles`` (default: the
      ``max_steps`` of the episode's scenario); with ``"leave"`` a robot terminates on the step
      it arrives and the remaining robots are truncated at ``max_cycles``.
    * *Infos*: the same keys on every step (``INFO_KEYS``), numbers, bools and fixed-shape
      arrays only: ``cell`` (row, col) int64, (-1, -1) while waiting; ``nest``; ``group``;
      ``slot``; ``waiting``; ``arrived``; ``collided``; ``action_mask`` (9,) int8, 1 for the
      moves the robot's own observation allows (``ObservationLayout.action_masks``). The
      episode's metrics (``cellular_ants_env.EPISODE_METRICS``) come from
      ``env.episode_metrics()``; ``info_metrics=True`` also puts them in
      ``infos[agent]["cellular_ants"]`` on the last step. ``infos="in_place"``
      (``EnvConfig.infos``) hands out one info dict per robot that each step updates in place
      (the same values; valid until the next ``step()`` or ``reset()``).
    * *State*: ``state()`` is the ``(H, W)`` int16 grid in the paper's cell codes
      (``cellular_ants_env.types.paper_cell_codes``).
    * *Backends* (``cellular_ants_env.config.BACKENDS``): ``"grid"`` (the CA, the default)
      and ``"physics"`` (``cellular_ants_env.backends.physics``): e-puck bodies in pymunk, one
      env step = one CA step of ``step_seconds`` simulated seconds in which each robot drives to the centre of
      the Moore cell it chose and then takes the cell under its centre; the obstacle, robot and
      pheromone channels come from 36 simulated IR rays and ground sensors. Same agents,
      spaces, layout and metrics; a move that hits something is stopped by the physics, and
      ``collided``/``collisions`` count pymunk contacts (``obstacle_contacts``,
      ``robot_contacts``). Infos add ``pose`` (3,) and ``true_cells`` (9,); episode metrics add
      ``cellular_ants_env.backends.physics.backend.PHYSICS_METRICS`` (simulated seconds, path
      length in mm, sensor error rates, cell length). Options: ``PhysicsOptions`` (``options=``, or
      its fields as keywords); the grid's: ``GridOptions`` (``kernels``).
    * *Slot swaps* (``slot_swaps=True``, the paper's formation control): after the moves of
      a step, formation neighbours that have crossed, the left one strictly beyond the right
      one along the formation axis (east for a row formation), both on the grid and not
      arrived, exchange slots, nests and slot start cells. A robot's observation then shows
      its new nest and slot; agent names never change. Swaps are counted in the episode's
      ``swaps``. A policy requests a swap by crossing its neighbour.
    * *Version history*: v0, first release; the physics backend added within v0. v1: a
      scenario given at ``reset(options={"scenario": ...})`` brings its own evaporation period
      and episode length (v0 kept the first scenario's); after a slot swap the progress reward
      counts toward the new nest; ``on_arrival="stay"`` is the default (v0 removed arrived
      robots); infos hold numbers and arrays only, with an action mask, and no ``episode``.
      v2: the observation's obstacle channel reads 2 on the frame (the grid's edge, the CA's
      fixed boundary state) and 1 on obstacles (v1: 1 on both); the option ``corner_cutting``.
      v3: four size-free fields end the observation (``nest_dir``, ``nest_near``, ``left_near``,
      ``right_near``: bounded whatever the map's size); the first 51 values are v2's.
    """

    metadata: ClassVar[dict[str, Any]] = {
        "name": "cellular_ants_v3",
        "render_modes": list(RENDER_MODES),
        "render_fps": 5,
        "is_parallelizable": True,
    }

    def __init__(
        self,
        scenario: str | Scenario | list[str | Scenario] = "paper_rect",
        backend: str = "grid",
        max_cycles: int | None = None,
        render_mode: str | None = None,
        **overrides: Any,
    ) -> None:
        check_choice("backend", backend, BACKEND_NAMES)
        if render_mode is not None:
            check_choice("render_mode", render_mode, RENDER_MODES)
        self.config, scenario_overrides = parse_options(backend, max_cycles, overrides)
        self.backend = backend
        self.render_mode = render_mode
        self._window: Any = None
        self._source = ScenarioSource.of(scenario, scenario_overrides)
        self.scenario = self._source.base
        #: the backend stepping this env (read-only use: renderers, evaluation tools, tests)
        self.simulation: Backend = make_backend([self.scenario], self.config)
        self._reset_done = False
        self._rng = np.random.default_rng()

        n = self.scenario.n_robots
        self.possible_agents = [f"robot_{i}" for i in range(n)]
        self._set_agents([])
        self._index = {name: i for i, name in enumerate(self.possible_agents)}
        self.layout: ObservationLayout = self.simulation.layout
        low, high = self.layout.bounds()
        box = spaces.Box(low, high, dtype=np.float32)
        self._dict_observations = self.config.observation_format == "dict"
        self._infos_in_place = self.config.infos == "in_place"
        self.observation_spaces: dict[str, spaces.Space[Any]] = {
            a: spaces.Dict({"observation": box, "action_mask": spaces.Box(0, 1, (N_ACTIONS,), dtype=np.int8)})
            if self._dict_observations
            else box
            for a in self.possible_agents
        }
        self.action_spaces: dict[str, spaces.Space[Any]] = {a: spaces.Discrete(N_ACTIONS) for a in self.possible_agents}
        self._live = np.zeros(0, dtype=np.int64)
        self._info_events = -1
        self._info_link_events = -1
        self._info_fixed: list[dict[str, Any]] = []
        self._cells = CellArrays(self.scenario.height, self.scenario.width)

    @property
    def world(self) -> World:
        """The CA world of a backend built on one (both backends here; read-only use, for
        renderers, tools and tests): not part of the backend contract, which the env itself keeps to."""
        world: World = getattr(self.simulation, "world")  # noqa: B009 - not in the Backend protocol
        return world

    @cached_property
    def state_space(self) -> spaces.Box:
        """The space of :meth:`state`: ``(H, W)`` int16 cell codes (the paper's, Eqs. 9.1-9.3, with
        a nest code), or with ``state_format="global"`` the ``(S,)`` float32 vector of
        ``layout.StateLayout``. Built when first asked for: its bounds are arrays of the map's size."""
        if self.config.state_format == "global":
            low, high = self.simulation.state_layout.bounds(MAX_STEPS)  # the step: any episode's
            return spaces.Box(low, high, dtype=np.float32)
        codes = paper_cell_codes(self.scenario.n_robots, self.scenario.levels)
        return spaces.Box(0, codes["nest"], (self.scenario.height, self.scenario.width), dtype=np.int16)

    def observation_space(self, agent: str) -> spaces.Space[Any]:
        """The observation ``Box`` (``observation_format="dict"``: a ``Dict`` of it and the
        action mask); the same object on every call."""
        return self.observation_spaces[agent]

    def action_space(self, agent: str) -> spaces.Space[Any]:
        """``Discrete(9)`` for every agent (the same object on every call)."""
        return self.action_spaces[agent]

    # ------------------------------------------------------------------ API
    def reset(
        self, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[dict[str, Any], dict[str, Any]]:
        """Start an episode. ``seed`` seeds the env's generator (used by procedural families
        to draw a training map). ``options={"scenario": ...}`` switches to another scenario
        of the same size and team (a preset name, ``"<family>/<seed>"`` or a ``Scenario``)."""
        if seed is not None:
            if isinstance(seed, (bool, np.bool_)) or not isinstance(seed, (int, np.integer)) or seed < 0:
                raise ValueError(f"seed must be a non-negative integer or None, got {seed!r}")
            self._rng = np.random.default_rng(seed)
        if options is not None and not isinstance(options, dict):
            raise ValueError(f"options must be a dict or None, got {type(options).__name__}")
        options = dict(options or {})  # other keys are ignored (PettingZoo's checks send some)
        scenario = self.scenario
        if "scenario" in options:
            scenario = self._source.named(options["scenario"])
            check_compatible([scenario], self.simulation.shape())  # before anything changes
        elif self._source.draws:
            scenario = self._source.draw(self._rng)
        self.scenario = scenario
        self.simulation.reseed(self._rng)
        obs = self.simulation.reset([scenario])
        self._reset_done = True
        self._set_agents(self.possible_agents[:])
        self._live = np.arange(len(self.agents))
        infos = self._infos(self.agents, self._live, np.zeros(len(self.agents), dtype=bool), obs[0])
        if self.render_mode == "human":
            self.render()
        return self._observations(obs[0], infos), infos

    def step(self, actions: ActionDict) -> tuple[dict[str, Any], ...]:
        """Apply one action per agent of ``env.agents`` and advance one CA step (see the spec card)."""
        if not self._reset_done:
            raise RuntimeError("step() called before reset(); call env.reset() first")
        agents = self.agents
        if not agents:
            raise RuntimeError("step() called after the episode ended; call env.reset() to start a new one")
        chosen = self._actions_array(actions, agents)
        result = self.simulation.step(chosen.reshape(1, -1))
        live = self._live
        bits = result.action_mask_bits
        if len(live) == self.simulation.n_robots:  # everyone is live: plain views, no gathers
            observations, reward_row, collided = result.observations[0], result.rewards[0], result.collided[0]
            bits = None if bits is None else bits[0]
        else:
            observations, reward_row, collided = (
                result.observations[0, live],
                result.rewards[0, live],
                result.collided[0, live],
            )
            bits = None if bits is None else bits[0, live]
        keyed = self._keyed
        rewards = keyed.zipped(reward_row.tolist())
        done = bool(result.done[0])
        truncated = bool(result.truncated[0])
        truncations = keyed.filled(truncated)
        arrived_now = None  # with "leave": the robots that arrived this step, who leave
        if self.config.on_arrival == "stay":
            # every robot stays to the end; then all terminate (all home) or all are truncated
            terminations = keyed.filled(done and not truncated)
        elif result.any_arrival:
            arrived_now = result.terminated[0, live]
            terminations = keyed.zipped(arrived_now.tolist())
        else:
            terminations = keyed.filled(False)
        infos = self._infos(agents, live, collided, observations, bits)
        obs = self._observations(observations, infos)
        if done:
            if self.config.info_metrics:
                metrics = self.simulation.episode_metrics(0)
                for info in infos.values():
                    info["cellular_ants"] = dict(metrics)
            self._live = live[:0]
            self._set_agents([])
        elif arrived_now is not None and arrived_now.any():  # leave: the arrived robots go
            keep = ~arrived_now
            self._live = live[keep]
            self._set_agents([a for a, k in zip(agents, keep.tolist()) if k])
        if self.render_mode == "human":
            self.render()
        return obs, rewards, terminations, truncations, infos

    def _set_agents(self, agents: list[str]) -> None:
        self.agents = agents
        self._agent_set = set(agents)
        self._keyed = AgentDicts(agents)

    def _observations(self, rows: npt.NDArray[np.float32], infos: dict[str, Any]) -> dict[str, Any]:
        """Each agent's observation row, or with ``observation_format="dict"`` the row and its
        action mask (the infos' array)."""
        if not self._dict_observations:
            return self._keyed.zipped(rows)
        return {a: {"observation": row, "action_mask": infos[a]["action_mask"]} for a, row in zip(self.agents, rows)}

    def _actions_array(self, actions: ActionDict, agents: list[str]) -> npt.NDArray[np.int64]:
        """``(N,)`` actions of every robot (0 for those without one) from the ``actions`` dict."""
        if not isinstance(actions, dict):
            raise ValueError(f"actions must be a dict of agent name -> action, got {type(actions).__name__}")
        if actions.keys() != self._agent_set:
            self._check_keys(actions, agents)
        values = list(map(actions.__getitem__, agents))
        kinds = set(map(type, values))
        array = None
        integers = kinds == {int} or all(  # the first test alone settles the commonest case
            issubclass(k, (int, np.integer)) and not issubclass(k, (bool, np.bool_)) for k in kinds
        )  # the common cases: Python ints, or numpy integers (a space's sample())
        if integers and len(values) < _NUMPY_BOUNDS_FROM:  # Python's min and max are faster on a few
            if min(values) >= 0 and max(values) < N_ACTIONS:
                array = np.array(values, dtype=np.int64)
        elif integers:
            try:
                taken = np.array(values)  # int64, uint64, or float/object when the kinds do not mix
            except OverflowError:  # a Python int past any integer dtype: named below
                taken = np.zeros(0)
            if taken.dtype.kind in "iu" and taken.min() >= 0 and taken.max() < N_ACTIONS:
                array = taken.astype(np.int64, copy=False)
        if array is None:  # anything else: one by one, the first bad value named
            array = np.array([_as_action(name, value) for name, value in zip(agents, values)], dtype=np.int64)
        if len(array) == self.simulation.n_robots:  # everyone is live
            return array
        chosen = np.zeros(self.simulation.n_robots, dtype=np.int64)
        chosen[self._live] = array
        return chosen

    def _check_keys(self, actions: ActionDict, agents: list[str]) -> None:
        """Unknown agents and missing actions are errors; an action for a robot that has left
        the episode (``on_arrival="leave"``) is checked and ignored."""
        live = self._agent_set
        for name, value in actions.items():
            if name not in self._index:
                raise ValueError(
                    f"actions: unknown agent {name!r}; agents are {self.possible_agents[0]}..{self.possible_agents[-1]}"
                )
            if name not in live:
                _as_action(name, value)
        missing = [a for a in agents if a not in actions]
        if missing:
            raise ValueError(
                f"actions: missing action for agent(s) {', '.join(missing)}; give one for every agent in env.agents"
            )

    def _infos(
        self,
        agents: list[str],
        live: npt.NDArray[np.int64],
        collided: npt.NDArray[np.bool_],
        observations: npt.NDArray[np.float32],
        bits: npt.NDArray[np.int64] | None = None,
    ) -> dict[str, Any]:
        """The infos of ``agents`` (robots ``live``): the same keys on every step (``INFO_KEYS``
        and the backend's ``info_keys``), numbers, bools and fixed-shape arrays only; the arrays
        are read-only and may be shared between agents and steps (they are never changed)."""
        sim = self.simulation
        facts = sim.facts(0)
        events, link_events = sim.versions()
        if events != self._info_events or len(live) != len(self._info_fixed):
            self._cache_info_fields(facts, live, (events, link_events))
        elif link_events != self._info_link_events:
            self._update_swapped_infos(facts, live, link_events)
        if bits is None:
            bits = mask_bits(self.layout.action_masks(observations, self.config.corner_cutting))
        everyone = len(live) == sim.n_robots
        cells = self._cells.of(facts.cell if everyone else facts.cell[live])
        masks = _MASK_OBJECTS[bits].tolist()
        if self._infos_in_place:  # the templates are the infos: updated, not copied
            for info, cell, hit, mask in zip(self._info_fixed, cells, collided.tolist(), masks):
                info["cell"] = cell
                info["collided"] = hit
                info["action_mask"] = mask
            infos = self._keyed.zipped(self._info_fixed)
        else:
            infos = {}
            for agent, fixed, cell, hit, mask in zip(agents, self._info_fixed, cells, collided.tolist(), masks):
                infos[agent] = info = fixed.copy()  # the template has every key already: no resizing
                info["cell"] = cell
                info["collided"] = hit
                info["action_mask"] = mask
        for row in self._waiting_rows:
            infos[agents[row]]["cell"] = _NO_CELL
        if self.simulation.info_keys:
            for key, values in self.simulation.extra_infos(live).items():
                for info, value in zip(infos.values(), values):
                    info[key] = value
        return infos

    def _cache_info_fields(self, facts: RobotFacts, live: npt.NDArray[np.int64], versions: tuple[int, int]) -> None:
        """Info fields of the live robots that change only on events (release, arrival, swap)."""
        nests = self._cells.of(facts.nest[live])
        arrived = (facts.status[live] == ARRIVED).tolist()
        waiting = (facts.status[live] == WAITING).tolist()
        self._info_fixed = [
            {
                "cell": nest,
                "nest": nest,
                "group": group,
                "slot": slot,
                "waiting": wait,
                "arrived": done,
                "collided": False,
                "action_mask": _NO_MASK,
            }
            for nest, group, slot, wait, done in zip(
                nests, facts.group[live].tolist(), facts.slot[live].tolist(), waiting, arrived
            )
        ]
        self._waiting_rows = np.flatnonzero(waiting).tolist()  # rows of the live robots still waiting
        self._info_events, self._info_link_events = versions

    def _update_swapped_infos(self, facts: RobotFacts, live: npt.NDArray[np.int64], link_events: int) -> None:
        """After a slot swap: the new slot and nest of the robots that swapped."""
        swapped = self.simulation.swapped()
        n = self.simulation.n_robots
        if len(live) != n:  # rows of the live robots among the swapped ones
            row_of = np.full(n, -1, dtype=np.int64)
            row_of[live] = np.arange(len(live))
            rows = row_of[swapped]
            swapped, rows = swapped[rows >= 0], rows[rows >= 0]
        else:
            rows = swapped
        fixed = self._info_fixed
        for k, slot, nest in zip(rows.tolist(), facts.slot[swapped].tolist(), self._cells.of(facts.nest[swapped])):
            info = fixed[k]  # a template (``infos="fresh"``: every step's infos are copies of it)
            info["slot"] = slot
            info["nest"] = nest
        self._info_link_events = link_events

    def state(self) -> npt.NDArray[Any]:
        """The state (``state_format``): the paper's cell codes, or the global state vector."""
        if not self._reset_done:
            raise RuntimeError("state() called before reset(); call env.reset() first")
        if self.config.state_format == "global":
            return self.simulation.global_states()[0]
        return self.simulation.state(0)

    def episode_metrics(self) -> dict[str, Any]:
        """Metrics of the current episode so far (the same keys as ``infos[...]["episode"]``)."""
        if not self._reset_done:
            raise RuntimeError("episode_metrics() called before reset(); call env.reset() first")
        return self.simulation.episode_metrics(0)

    def arrival_steps(self) -> list[int]:
        """The step at which each robot (``possible_agents`` order) reached its nest, -1 if it has not."""
        if not self._reset_done:
            raise RuntimeError("arrival_steps() called before reset(); call env.reset() first")
        return [int(t) for t in self.simulation.facts(0).arrival_step]

    def formation_deviation(self) -> list[float]:
        """Each subgroup's largest formation-pair deviation now (see
        :mod:`cellular_ants_env.core.formation`): 0 when its robots are level, -1 while none of
        them is on the grid."""
        if not self._reset_done:
            raise RuntimeError("formation_deviation() called before reset(); call env.reset() first")
        f = self.simulation.facts(0)
        remaining = remaining_distance(f.robot_rc[None], f.nest_rc[None])
        deviation = group_deviation(f.status[None], f.neighbour[None], f.group[None], remaining, self.scenario.n_groups)
        return deviation[0].tolist()

    def render(self) -> npt.NDArray[np.uint8] | str | None:
        if self.render_mode is None:
            return None
        if not self._reset_done:
            raise RuntimeError("render() called before reset(); call env.reset() first")
        if self.render_mode == "ansi":
            return self.simulation.render_text(0)
        frame = self.simulation.render_rgb(0)
        if self.render_mode == "human":
            if self._window is None:
                from cellular_ants_env.render.window import Window

                self._window = Window(f"cellular ants: {self.scenario.name}", self.metadata["render_fps"])
            self._window.show(frame)
            return None
        return frame

    def close(self) -> None:
        """Close the window of ``render_mode="human"``, if one is open."""
        if self._window is not None:
            self._window.close()
            self._window = None


#: The info keys of every agent on every step, on every backend (a backend adds its ``info_keys``).
INFO_KEYS: tuple[str, ...] = ("cell", "nest", "group", "slot", "waiting", "arrived", "collided", "action_mask")
_NO_MASK = MASK_ROWS[0]
#: from this many actions numpy checks their bounds faster than Python's min and max
_NUMPY_BOUNDS_FROM = 64
#: ``MASK_ROWS`` as an object array: every robot's mask in one gather
_MASK_OBJECTS = np.empty(len(MASK_ROWS), dtype=object)
for _bits, _row in enumerate(MASK_ROWS):
    _MASK_OBJECTS[_bits] = _row
_NO_CELL = np.full(2, -1, dtype=np.int64)
_NO_CELL.setflags(write=False)
_ALLOWED_ACTIONS = ", ".join(f"{i} ({name})" for i, name in enumerate(ACTION_NAMES))


def _as_action(name: str, value: Any) -> int:
    """``value`` as an action index, or a ``ValueError`` naming the agent and the allowed values.
    Any integer type is taken (Python, numpy signed or unsigned, a 0-d integer array); bools,
    floats and anything else are refused."""
    if isinstance(value, np.ndarray) and value.shape == () and value.dtype.kind in "iu":
        value = value[()]
    if isinstance(value, (int, np.integer)) and not isinstance(value, (bool, np.bool_)) and 0 <= value < N_ACTIONS:
        return int(value)
    raise ValueError(
        f"actions[{name!r}] must be an integer in 0..{N_ACTIONS - 1} ({_ALLOWED_ACTIONS}); "
        f"got {value!r} ({type(value).__name__})"
    )


class AgentDicts:
    """New dicts keyed by ``agents`` in their order, made by copying a dict that already has
    every key (a copy costs a tenth of building a dict of 1,000 keys one by one)."""

    def __init__(self, agents: list[str]) -> None:
        self.agents = agents
        self._keys: dict[str, Any] = dict.fromkeys(agents)
        self._filled: dict[bool, dict[str, bool]] = {}

    def filled(self, value: bool) -> dict[str, bool]:
        """``{agent: value}``: a new dict."""
        full = self._filled.get(value)
        if full is None:
            full = self._filled[value] = dict.fromkeys(self.agents, value)
        return full.copy()

    def zipped(self, values: Iterable[Any]) -> dict[str, Any]:
        """``{agent: value}`` pairing ``agents`` with ``values`` in order: a new dict."""
        out = self._keys.copy()
        out.update(zip(self.agents, values))
        return out


class CellArrays:
    """The read-only ``(row, col)`` int64 array of each padded flat cell of an ``height`` x
    ``width`` map, one shared array per cell, made when a robot first stands on it. A few robots'
    arrays come from a dict; many robots' in one gather from a table of a pointer per cell
    (made on the first such look-up: a small team on a large map does not pay for it)."""

    #: below this many robots a dict look-up per robot is faster than numpy's gathers
    GATHER_FROM: ClassVar[int] = 48

    def __init__(self, height: int, width: int) -> None:
        self._n_cells = (height + 2) * (width + 2)
        self._by_cell = _CellDict(width + 2)
        self._table: npt.NDArray[np.object_] | None = None
        self._in_table = np.zeros(0, dtype=bool)

    def of(self, flat: npt.NDArray[np.int64]) -> list[npt.NDArray[np.int64]]:
        """The arrays of flat cells ``flat``, in order."""
        if len(flat) < self.GATHER_FROM:
            return list(map(self._by_cell.__getitem__, flat.tolist()))
        table = self._table
        if table is None:
            table = self._table = np.empty(self._n_cells, dtype=object)
            self._in_table = np.zeros(self._n_cells, dtype=bool)
        if not self._in_table[flat].all():
            for cell in np.unique(flat[~self._in_table[flat]]).tolist():
                table[cell] = self._by_cell[cell]
            self._in_table[flat] = True
        gathered: list[npt.NDArray[np.int64]] = table[flat].tolist()
        return gathered


class _CellDict(dict[int, npt.NDArray[np.int64]]):
    """Flat cell -> its read-only ``(row, col)`` array, made on the first look-up."""

    def __init__(self, padded_width: int) -> None:
        super().__init__()
        self._padded_width = padded_width

    def __missing__(self, cell: int) -> npt.NDArray[np.int64]:
        array = np.array(divmod(cell, self._padded_width), dtype=np.int64) - 1
        array.setflags(write=False)
        self[cell] = array
        return array
