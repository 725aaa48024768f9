"""The PettingZoo ``ParallelEnv`` of cellular robotic ants, over any registered backend."""

from __future__ import annotations

from typing import Any, ClassVar, NoReturn

import numpy as np
import numpy.typing as npt
from gymnasium import spaces
from pettingzoo import ParallelEnv

from cellular_ants_env.backends import BACKEND_NAMES, Backend, make_backend
from cellular_ants_env.core.formation import group_deviation, remaining_distance
from cellular_ants_env.core.scenario import Scenario
from cellular_ants_env.core.world import World, check_compatible
from cellular_ants_env.env.setup import ScenarioSource, parse_options
from cellular_ants_env.errors import check_choice
from cellular_ants_env.layout import ObservationLayout
from cellular_ants_env.render import render_text
from cellular_ants_env.types import ACTION_NAMES, ARRIVED, N_ACTIONS, WAITING, paper_cell_codes

RENDER_MODES = ("rgb_array", "ansi", "human")
ActionDict = dict[str, Any]


class CellularAntsEnv(ParallelEnv):
    """Cellular robotic ants crossing an unknown area in formation.

    **Spec card** (version ``v1``)

    * *Description*: ``n_groups`` subgroups of robots in a straight-line formation cross a
      grid with static and moving obstacles to their nests. Each robot sees its Moore
      neighbourhood (3x3) and what it knows locally; robots lay pheromone on the cells they
      leave, which evaporates one level every ``evaporation_period`` steps (Ioannidis,
      Sirakoulis and Andreadis, 2015).
    * *Agents*: ``robot_0 .. robot_{n-1}``, all present from reset. Robot ``i`` is slot
      ``i % group_size`` (left to right) of group ``i // group_size``. A robot of a later group
      waits off-grid until released (observation field ``waiting`` = 1; its action is
      ignored, any valid action is accepted). A robot on its nest terminates and stays there
      as an occupied cell.
    * *Actions*: ``Discrete(9)``: 0 stay, 1 N, 2 NE, 3 E, 4 SE, 5 S, 6 SW, 7 W, 8 NW
      (``cellular_ants_env.MOVES``). A move into an obstacle, the frame, a cell a robot
      occupied at the start of the step, or a cell a lower-index robot also moves into does
      not happen and counts as a collision for that robot (robots that would swap cells both
      collide). Actions must be given for exactly the live agents (``env.agents``); an action
      for an unknown or finished agent, or one that is not an integer in 0..8, is an error.
    * *Observations*: ``Box`` of ``float32``, fields listed by ``ObservationLayout``
      (``env.layout``): the Moore cells' obstacle, robot, pheromone-level and nest channels,
      heading, offset to the nest, offset from the slot's start, slot offset from the centre,
      the two formation neighbours' offsets (radio), waiting and arrived flags.
    * *Rewards*: per robot, ``RewardWeights``: progress in geodesic steps toward its nest,
      collision penalty, formation penalty, arrival bonus, step cost.
    * *Termination*: a robot terminates on the step it reaches its nest; all remaining robots
      are truncated at ``max_cycles`` (default: the ``max_steps`` of the episode's scenario).
    * *Infos*: ``cell`` (row, col) or None while waiting, ``nest``, ``group``, ``slot``,
      ``arrived``, ``collided``; on the step an episode ends every returned agent's info also
      holds ``episode``, the metrics of ``cellular_ants_env.EPISODE_METRICS``.
    * *State*: ``state()`` is the ``(H, W)`` int16 grid in the paper's cell codes
      (``cellular_ants_env.types.paper_cell_codes``).
    * *Backends* (``cellular_ants_env.backends.BACKENDS``): ``"grid"`` (the CA, the default)
      and ``"physics"`` (``cellular_ants_env.backends.physics``): e-puck bodies in pymunk, one
      env step = one CA step of ``physics.step_seconds`` simulated seconds in which each robot drives to the centre of
      the Moore cell it chose and then takes the cell under its centre; the obstacle, robot and
      pheromone channels come from 36 simulated IR rays and ground sensors. Same agents,
      spaces, layout and metrics; a move that hits something is stopped by the physics, and
      ``collided``/``collisions`` count pymunk contacts (``obstacle_contacts``,
      ``robot_contacts``). Infos add ``pose`` and ``true_cells``; episode metrics add
      ``cellular_ants_env.backends.physics.backend.PHYSICS_METRICS`` (simulated seconds, path
      length in mm, sensor error rates, cell length). Options: ``physics={...}`` (``PhysicsConfig``).
    * *Slot swaps* (``slot_swaps=True``, the paper's formation control): after the moves of
      a step, formation neighbours that have crossed, the left one strictly beyond the right
      one along the formation axis (east for a row formation), both on the grid and not
      arrived, exchange slots, nests and slot start cells. A robot's observation then shows
      its new nest and slot; agent names never change. Swaps are counted in the episode's
      ``swaps``. A policy requests a swap by crossing its neighbour.
    * *Version history*: v0, first release; the physics backend added within v0. v1: a
      scenario given at ``reset(options={"scenario": ...})`` brings its own evaporation period
      and episode length (v0 kept the first scenario's).
    """

    metadata: ClassVar[dict[str, Any]] = {
        "name": "cellular_ants_v1",
        "render_modes": list(RENDER_MODES),
        "render_fps": 5,
        "is_parallelizable": True,
    }

    def __init__(
        self,
        scenario: str | Scenario = "paper_rect",
        backend: str = "grid",
        max_cycles: int | None = None,
        render_mode: str | None = None,
        **overrides: Any,
    ) -> None:
        check_choice("backend", backend, BACKEND_NAMES)
        if render_mode is not None:
            check_choice("render_mode", render_mode, RENDER_MODES)
        self.config, scenario_overrides = parse_options(max_cycles, overrides)
        self.backend = backend
        self.render_mode = render_mode
        self._window: Any = None
        self._source = ScenarioSource.of(scenario, scenario_overrides)
        self.scenario = self._source.base
        #: the backend stepping this env (read-only use: renderers, evaluation tools, tests)
        self.simulation: Backend = make_backend(backend, [self.scenario], self.config)
        self._reset_done = False
        self._rng = np.random.default_rng()

        n = self.scenario.n_robots
        self.possible_agents = [f"robot_{i}" for i in range(n)]
        self.agents: list[str] = []
        self._index = {name: i for i, name in enumerate(self.possible_agents)}
        self.layout: ObservationLayout = self.simulation.layout
        low, high = self.layout.bounds()
        self.observation_spaces = {a: spaces.Box(low, high, dtype=np.float32) for a in self.possible_agents}
        self.action_spaces = {a: spaces.Discrete(N_ACTIONS) for a in self.possible_agents}
        codes = paper_cell_codes(n, self.scenario.levels)
        self.state_space = spaces.Box(0, codes["nest"], (self.scenario.height, self.scenario.width), dtype=np.int16)
        self._live = np.zeros(0, dtype=np.int64)
        self._info_events = -1
        self._info_link_events = -1
        self._info_fixed: list[dict[str, Any]] = []
        pw = self.scenario.width + 2
        #: (row, col) of every local flat cell of the padded grid
        self._cell_of = [(k // pw - 1, k % pw - 1) for k in range((self.scenario.height + 2) * pw)]

    @property
    def world(self) -> World:
        """The underlying CA world (for renderers and evaluation tools; read-only use)."""
        return self.simulation.world

    def observation_space(self, agent: str) -> spaces.Box:
        return self.observation_spaces[agent]

    def action_space(self, agent: str) -> spaces.Discrete:
        return self.action_spaces[agent]

    # ------------------------------------------------------------------ API
    def reset(
        self, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[dict[str, Any], dict[str, Any]]:
        """Start an episode. ``seed`` seeds the env's generator (used by procedural families
        to draw a training map). ``options={"scenario": ...}`` switches to another scenario
        of the same size and team (a preset name, ``"<family>/<seed>"`` or a ``Scenario``)."""
        if seed is not None:
            self._rng = np.random.default_rng(seed)
        options = dict(options or {})  # other keys are ignored (PettingZoo's checks send some)
        scenario = self.scenario
        if "scenario" in options:
            scenario = self._source.named(options["scenario"])
            check_compatible([scenario], self.world.shape())  # before anything changes
        elif self._source.family is not None:
            scenario = self._source.draw(self._rng)
        self.scenario = scenario
        self.simulation.reseed(self._rng)
        obs = self.simulation.reset([scenario])
        self._reset_done = True
        self.agents = self.possible_agents[:]
        self._agent_set = set(self.agents)
        self._live = np.arange(len(self.agents))
        infos = self._infos(self.agents, self._live, np.zeros(len(self.agents), dtype=bool))
        if self.render_mode == "human":
            self.render()
        return dict(zip(self.agents, obs[0])), infos

    def step(self, actions: ActionDict) -> tuple[dict[str, Any], ...]:
        """Apply one action per live agent and advance one CA step."""
        if not self._reset_done:
            raise RuntimeError("step() called before reset(); call env.reset() first")
        agents = self.agents
        if not agents:
            raise RuntimeError("step() called after the episode ended; call env.reset() to start a new one")
        chosen = self._actions_array(actions, agents)
        result = self.simulation.step(chosen[None, :])
        live = self._live
        everyone = len(live) == self.simulation.n_robots
        terminated = result.terminated[0, live]
        truncated = bool(result.truncated[0])
        obs = dict(zip(agents, result.observations[0] if everyone else result.observations[0, live]))
        rewards = dict(zip(agents, result.rewards[0, live].tolist()))
        if result.terminated is self.simulation.world.no_arrival:
            terminations = dict.fromkeys(agents, False)
        else:
            terminations = dict(zip(agents, terminated.tolist()))
        truncations = dict.fromkeys(agents, truncated)
        infos = self._infos(agents, live, result.collided[0, live])
        if result.done[0]:
            episode = self.simulation.episode_metrics(0)
            for info in infos.values():
                info["episode"] = dict(episode)
            self.agents, self._live, self._agent_set = [], live[:0], set()
        elif True in terminations.values():
            keep = ~terminated
            self._live = live[keep]
            self.agents = [a for a, k in zip(agents, keep.tolist()) if k]
            self._agent_set = set(self.agents)
        if self.render_mode == "human":
            self.render()
        return obs, rewards, terminations, truncations, infos

    def _actions_array(self, actions: ActionDict, agents: list[str]) -> npt.NDArray[np.int64]:
        if not isinstance(actions, dict):
            raise ValueError(f"actions must be a dict of agent name -> action, got {type(actions).__name__}")
        if len(actions) != len(agents) or actions.keys() != self._agent_set:
            self._explain_keys(actions, agents)
        values = list(map(actions.__getitem__, agents))
        kinds = set(map(type, values))
        if kinds == {int}:  # the common case: plain Python ints
            array = np.array(values, dtype=np.int64)
        else:
            if not all(issubclass(k, (int, np.integer, np.ndarray)) and k is not bool for k in kinds):
                self._explain_values(values, agents)
            try:
                array = np.asarray(values)
            except ValueError:  # ragged: some value is not a scalar
                self._explain_values(values, agents)
            if array.shape != (len(agents),) or array.dtype.kind not in "iu":
                self._explain_values(values, agents)
        if array.min() < 0 or array.max() >= N_ACTIONS:
            self._explain_values(values, agents)
        chosen = np.zeros(self.simulation.n_robots, dtype=np.int64)
        chosen[self._live] = array
        return chosen

    def _explain_keys(self, actions: ActionDict, agents: list[str]) -> NoReturn:
        live = set(agents)
        for name in actions:
            if name not in self._index:
                raise ValueError(
                    f"actions: unknown agent {name!r}; agents are {self.possible_agents[0]}..{self.possible_agents[-1]}"
                )
            if name not in live:
                raise ValueError(f"actions: agent {name!r} has finished this episode; give actions only for env.agents")
        missing = [a for a in agents if a not in actions]
        raise ValueError(
            f"actions: missing action for live agent(s) {', '.join(missing)}; give one for every agent in env.agents"
        )

    @staticmethod
    def _explain_values(values: list[Any], agents: list[str]) -> NoReturn:
        allowed = ", ".join(f"{i} ({name})" for i, name in enumerate(ACTION_NAMES))
        for name, value in zip(agents, values):
            ok = isinstance(value, (int, np.integer)) and not isinstance(value, bool) and 0 <= int(value) < N_ACTIONS
            if not ok and not (
                isinstance(value, np.ndarray)
                and value.shape == ()
                and value.dtype.kind in "iu"
                and 0 <= int(value) < N_ACTIONS
            ):
                raise ValueError(
                    f"actions[{name!r}] must be an integer in 0..{N_ACTIONS - 1} ({allowed}); got {value!r}"
                )
        raise ValueError(f"actions must be integers in 0..{N_ACTIONS - 1} ({allowed})")

    def _infos(self, agents: list[str], live: npt.NDArray[np.int64], collided: npt.NDArray[np.bool_]) -> dict[str, Any]:
        world = self.simulation.world
        if world.events != self._info_events or len(live) != len(self._info_fixed):
            self._cache_info_fields(world, live)
        elif world.link_events != self._info_link_events:
            self._update_swapped_infos(world, live)
        cells: list[Any] = list(map(self._cell_of.__getitem__, world.position[0, live].tolist()))
        if self._any_waiting:
            waiting = (world.status[0, live] == WAITING).tolist()
            cells = [None if w else c for w, c in zip(waiting, cells)]
        infos = {}
        for agent, fixed, cell, hit in zip(agents, self._info_fixed, cells, collided.tolist()):
            info = fixed.copy()  # the template has every key already: no resizing
            info["cell"] = cell
            info["collided"] = hit
            infos[agent] = info
        if self.simulation.info_keys:
            for key, values in self.simulation.extra_infos(live).items():
                for info, value in zip(infos.values(), values):
                    info[key] = value
        return infos

    def _cache_info_fields(self, world: World, live: npt.NDArray[np.int64]) -> None:
        """Info fields of the live robots that change only on events (release, arrival, swap)."""
        nests = [tuple(rc) for rc in world.nest_rc[0, live].tolist()]
        arrived = (world.status[0, live] == ARRIVED).tolist()
        self._info_fixed = [
            {"cell": None, "nest": nest, "group": group, "slot": slot, "arrived": done, "collided": False}
            for nest, group, slot, done in zip(
                nests, world.group[0, live].tolist(), world.slot[0, live].tolist(), arrived
            )
        ]
        self._any_waiting = bool((world.status[0, live] == WAITING).any())
        self._info_events = world.events
        self._info_link_events = world.link_events

    def _update_swapped_infos(self, world: World, live: npt.NDArray[np.int64]) -> None:
        """After a slot swap: the new slot and nest of the robots that swapped."""
        position = {int(r): k for k, r in enumerate(live.tolist())}
        for robot in world.swapped.tolist():
            k = position.get(robot)
            if k is not None:
                fixed = self._info_fixed[k] = dict(self._info_fixed[k])
                fixed["slot"] = int(world.slot[0, robot])
                fixed["nest"] = tuple(world.nest_rc[0, robot].tolist())
        self._info_link_events = world.link_events

    def state(self) -> npt.NDArray[np.int16]:
        if not self._reset_done:
            raise RuntimeError("state() called before reset(); call env.reset() first")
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
        return [int(t) for t in self.world.arrival_step[0]]

    def formation_deviation(self) -> list[float]:
        """Each subgroup's largest formation-pair deviation now (see
        :mod:`cellular_ants_env.core.formation`): 0 when its robots are level, -1 while none of
        them is on the grid."""
        if not self._reset_done:
            raise RuntimeError("formation_deviation() called before reset(); call env.reset() first")
        w = self.world
        remaining = remaining_distance(w.robot_rc, w.nest_rc)
        return group_deviation(w.status, w.neighbour, w.group, remaining, self.scenario.n_groups)[0].tolist()

    def render(self) -> npt.NDArray[np.uint8] | str | None:
        if self.render_mode is None:
            return None
        if not self._reset_done:
            raise RuntimeError("render() called before reset(); call env.reset() first")
        if self.render_mode == "ansi":
            return render_text(self.simulation.world, 0)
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
