"""A stable-baselines3 ``VecEnv`` of cellular ants: every robot of every environment is a slot.

``n_envs`` environments are stepped together by the batched simulation (one vectorised step,
no Python loop over environments); slot ``b * N + i`` is robot ``i`` of environment ``b``, for
the whole run. One shared policy acts for all slots.

An environment's episode ends when all its robots are home or at ``max_cycles``. Until then a
robot that has not been released yet, or has arrived, keeps its slot in an absorbing state: its
observation says so (``waiting`` / ``arrived``), its reward is 0 and its action is ignored. At
the end every slot of that environment is done once; its ``info`` holds
``terminal_observation`` and ``TimeLimit.truncated`` (True unless every robot got home, so SB3
bootstraps truncated episodes), and the environment's first slot holds its metrics as
``cellular_ants``. That environment alone is then reset (a new map for a family), as SB3's
vector envs do. No slot ever sees another robot's or another episode's observation or reward.

Importing this module needs stable-baselines3 (``pip install 'cellular-ants-env[train]'``).
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np
import numpy.typing as npt
from gymnasium import spaces
from stable_baselines3.common.vec_env.base_vec_env import VecEnv, VecEnvIndices, VecEnvStepReturn

from cellular_ants_env.backends import batched_backend, make_backend
from cellular_ants_env.core.scenario import Scenario
from cellular_ants_env.env.setup import ScenarioSource, parse_options
from cellular_ants_env.errors import check_int
from cellular_ants_env.layout import MASK_ROWS, mask_bits
from cellular_ants_env.types import N_ACTIONS

#: ``MASK_TABLE[bits]``: the bool action mask of a bit set (``layout.mask_bits``)
MASK_TABLE = np.array(MASK_ROWS, dtype=bool)


class SlotVecEnv(VecEnv):
    """What the vector envs whose slots are robots of batched simulations share: their slots are
    not separate envs, so attributes are the vector env's own, none can be set per slot, and the
    one method a slot answers is ``action_masks`` (what sb3-contrib's MaskablePPO calls)."""

    def action_masks(self) -> npt.NDArray[np.bool_]:
        raise NotImplementedError

    def get_attr(self, attr_name: str, indices: VecEnvIndices = None) -> list[Any]:
        return [getattr(self, attr_name) for _ in self._get_indices(indices)]

    def set_attr(self, attr_name: str, value: Any, indices: VecEnvIndices = None) -> None:
        name = type(self).__name__
        raise AttributeError(f"the slots of {name} share batched simulations; cannot set {attr_name!r} per slot")

    def env_method(
        self, method_name: str, *method_args: Any, indices: VecEnvIndices = None, **method_kwargs: Any
    ) -> list[Any]:
        """Only ``"action_masks"``: each slot's mask."""
        if method_name == "action_masks":
            masks = self.action_masks()
            return [masks[i] for i in self._get_indices(indices)]
        raise AttributeError(f"the slots of {type(self).__name__} are not separate envs; no method {method_name!r}")

    def env_is_wrapped(self, wrapper_class: type, indices: VecEnvIndices = None) -> list[bool]:
        return [False for _ in self._get_indices(indices)]


#: Most environments one vector env batches (checked before any scenario is drawn).
MAX_ENVS = 65_536


class CellularAntsVecEnv(SlotVecEnv):
    """``n_envs`` batched environments of ``scenario``, one slot per robot (see module doc)."""

    def __init__(
        self,
        scenario: str | Scenario | list[str | Scenario] = "paper_rect",
        n_envs: int = 64,
        max_cycles: int | None = None,
        seed: int | None = None,
        **overrides: Any,
    ) -> None:
        self.n_envs = check_int("n_envs", n_envs, minimum=1, maximum=MAX_ENVS)
        if seed is not None:
            check_int("seed", seed, minimum=0)
        name = overrides.pop("backend", "grid")
        hint = f"; evaluate on it with parallel_env(..., backend={name!r})"
        backend = batched_backend(name, "CellularAntsVecEnv", hint)
        config, scenario_overrides = parse_options(backend, max_cycles, overrides)
        if config.observation_format != "box":
            raise ValueError(
                f"observation_format: CellularAntsVecEnv gives (n_envs * N, D) arrays (allowed: 'box'); its "
                f"masks come from action_masks(), which MaskablePPO reads; got {config.observation_format!r}"
            )
        if config.on_arrival != "stay":
            raise ValueError(
                f"on_arrival: every robot of CellularAntsVecEnv keeps its slot until its episode ends "
                f"(allowed: 'stay'); got {config.on_arrival!r}"
            )
        self.source = ScenarioSource.of(scenario, scenario_overrides)
        self._rng = np.random.default_rng(seed)
        self.scenarios = [self.source.draw(self._rng) for _ in range(self.n_envs)]
        self.sim = make_backend(self.scenarios, config)
        self._corner_cutting = config.corner_cutting
        self.n_robots = self.sim.n_robots
        self.layout = self.sim.layout
        low, high = self.layout.bounds()
        self.render_mode = "rgb_array"
        super().__init__(
            self.n_envs * self.n_robots, spaces.Box(low, high, dtype=np.float32), spaces.Discrete(N_ACTIONS)
        )
        self._actions = np.zeros((self.n_envs, self.n_robots), dtype=np.int64)
        #: the empty info dicts handed out step after step; one a caller wrote into is replaced
        self._empty_infos: list[dict[str, Any]] = [{} for _ in range(self.num_envs)]
        self._obs: npt.NDArray[np.float32] | None = None
        self._mask_bits: npt.NDArray[np.int64] | None = None  # (num_envs,) of the latest observations

    # ------------------------------------------------------------------ VecEnv API
    def reset(self) -> npt.NDArray[np.float32]:
        seed = self._seeds[0]  # PPO(seed=...) seeds the vector env through VecEnv.seed
        if seed is not None:
            self._rng = np.random.default_rng(seed)
        self._reset_seeds()
        self.scenarios = [self.source.draw(self._rng) for _ in range(self.n_envs)]
        obs = self.sim.reset(self.scenarios)
        self._obs = obs.reshape(self.num_envs, -1)
        self._mask_bits = mask_bits(self.layout.action_masks(self._obs, self._corner_cutting))
        return self._obs.copy()

    def step_async(self, actions: npt.ArrayLike) -> None:
        try:
            array = np.asarray(actions)
        except (ValueError, TypeError):
            array = np.asarray(actions, dtype=object)
        integral = array.dtype.kind in "iu" or (
            array.dtype.kind == "f" and bool(np.isfinite(array).all()) and bool((np.mod(array, 1) == 0).all())
        )
        if array.size != self.num_envs or not integral:
            raise ValueError(
                f"actions must hold {self.num_envs} integers in 0..{N_ACTIONS - 1} (one per slot), "
                f"got shape {array.shape} and dtype {array.dtype}"
            )
        array = array.astype(np.int64).reshape(self.n_envs, self.n_robots)
        if array.min() < 0 or array.max() >= N_ACTIONS:
            raise ValueError(f"actions must be integers in 0..{N_ACTIONS - 1}, got values {array.min()}..{array.max()}")
        self._actions = array

    def step_wait(self) -> VecEnvStepReturn:
        if self._obs is None:
            raise RuntimeError("step() called before reset(); call reset() first")
        result = self.sim.step(self._actions)
        bits = result.action_mask_bits
        rewards = result.rewards.astype(np.float32).reshape(-1)
        obs = result.observations.reshape(self.num_envs, -1)
        dones = np.zeros(self.num_envs, dtype=bool)
        infos = self._fresh_infos()
        ended = np.flatnonzero(result.done).tolist()
        if ended:
            n = self.n_robots
            slots = (np.asarray(ended)[:, None] * n + np.arange(n)).reshape(-1)
            dones[slots] = True
            terminal = obs[slots]  # one copy of every ended slot's last observation, one row each
            for k, b in enumerate(ended):
                metrics = self.sim.episode_metrics(b)
                truncated = not metrics["success"]
                for j, slot in enumerate(range(b * n, (b + 1) * n)):
                    infos[slot] = {"terminal_observation": terminal[k * n + j], "TimeLimit.truncated": truncated}
                infos[b * n]["cellular_ants"] = metrics
            fresh = [self.source.draw(self._rng) for _ in ended]
            for b, scenario in zip(ended, fresh):
                self.scenarios[b] = scenario
            obs = self.sim.reset_envs(ended, fresh).reshape(self.num_envs, -1)
            bits = None
        # the masks are kept as bits, so the observations (fresh every step) go out uncopied
        self._mask_bits = (
            mask_bits(self.layout.action_masks(obs, self._corner_cutting)) if bits is None else bits.reshape(-1)
        )
        self._obs = obs
        return obs, rewards, dones, infos

    def _fresh_infos(self) -> list[dict[str, Any]]:
        """This step's info list: a new list of empty dicts. The empty dicts are reused from step
        to step (building 2,560 a step cost a quarter of a 256-env step); one that a caller
        (VecMonitor, a wrapper) wrote into is replaced by a new one first, so nothing written
        into one step's infos shows in a later step's. A list kept from an earlier step shares
        its still-empty dicts with later lists: copy an info before writing into one you keep."""
        pool = self._empty_infos
        if any(pool):  # an empty dict is false: one pass in C, and usually nothing to replace
            for i, info in enumerate(pool):
                if info:
                    pool[i] = {}
        return list(pool)

    def close(self) -> None:
        """Nothing to release."""

    def render(self, mode: str | None = None) -> npt.NDArray[np.uint8] | None:
        """Environment 0 as an RGB frame."""
        return self.sim.render_rgb(0)

    def get_images(self) -> Sequence[npt.NDArray[np.uint8] | None]:
        frames = [self.sim.render_rgb(b) for b in range(self.n_envs)]
        return [frames[slot // self.n_robots] for slot in range(self.num_envs)]

    # ------------------------------------------------------------------ helpers
    def action_masks(self) -> npt.NDArray[np.bool_]:
        """``(num_envs, 9)`` legal actions for sb3-contrib's MaskablePPO: the same masks as the
        ParallelEnv's ``infos[agent]["action_mask"]`` (``ObservationLayout.action_masks``)."""
        if self._mask_bits is None:
            raise RuntimeError("action_masks() called before reset()")
        return MASK_TABLE[self._mask_bits]
