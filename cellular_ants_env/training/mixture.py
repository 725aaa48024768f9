"""Several batched vector envs as one SB3 ``VecEnv``: training on maps of different sizes.

A :class:`~cellular_ants_env.training.vec_env.CellularAntsVecEnv` batches maps of one size and
team. ``MixtureVecEnv(parts)`` puts the slots of several of them one after another (part 0's
slots first), so one shared policy learns on all of them at once: the paper's grid, the traps,
corridors and mazes, the Webots lattice. Its observation space is the union of the parts'
(their fields are the same; only the offsets' bounds grow with the map), or, with ``fields``,
the named fields alone (``ObservationLayout.columns``; e.g. the size-free ones without the raw
offsets), which the checkpoint then records so that evaluation reads the same columns.

Importing this module needs stable-baselines3 (``pip install 'cellular-ants-env[train]'``).
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np
import numpy.typing as npt
from gymnasium import spaces
from stable_baselines3.common.vec_env.base_vec_env import VecEnvStepReturn

from cellular_ants_env.layout import FIELD_SIZES
from cellular_ants_env.training.vec_env import CellularAntsVecEnv, SlotVecEnv
from cellular_ants_env.types import N_ACTIONS


class MixtureVecEnv(SlotVecEnv):
    """The slots of ``parts`` one after another (see the module docstring)."""

    def __init__(self, parts: Sequence[CellularAntsVecEnv], fields: Sequence[tuple[str, int]] | None = None) -> None:
        if not parts:
            raise ValueError("MixtureVecEnv needs at least one part (a CellularAntsVecEnv)")
        for k, part in enumerate(parts):
            if not isinstance(part, CellularAntsVecEnv):
                raise ValueError(f"parts[{k}] must be a CellularAntsVecEnv, got {type(part).__name__}")
        self.parts = list(parts)
        #: the observation fields the policy sees, in order (all of them by default)
        self.fields: tuple[tuple[str, int], ...] = tuple(
            (str(n), int(k)) for n, k in (fields if fields is not None else FIELD_SIZES)
        )
        self.columns = self.parts[0].layout.columns(self.fields)
        low = np.min([p.observation_space.low for p in self.parts], axis=0)  # type: ignore[attr-defined]
        high = np.max([p.observation_space.high for p in self.parts], axis=0)  # type: ignore[attr-defined]
        space = spaces.Box(low[self.columns], high[self.columns], dtype=np.float32)
        self._edges = np.cumsum([0] + [p.num_envs for p in self.parts])
        self.render_mode = "rgb_array"
        super().__init__(int(self._edges[-1]), space, spaces.Discrete(N_ACTIONS))

    # ------------------------------------------------------------------ VecEnv API
    def seed(self, seed: int | None = None) -> Sequence[int | None]:
        """Seed every part (part ``k`` with ``seed + k``) for its next reset."""
        for k, part in enumerate(self.parts):
            part.seed(None if seed is None else seed + k)
        return [seed] * self.num_envs

    def reset(self) -> npt.NDArray[np.float32]:
        return np.concatenate([part.reset()[:, self.columns] for part in self.parts])

    def step_async(self, actions: npt.ArrayLike) -> None:
        array = np.asarray(actions)
        if array.shape[:1] != (self.num_envs,):
            raise ValueError(f"actions must hold {self.num_envs} values (one per slot), got shape {array.shape}")
        for k, part in enumerate(self.parts):
            part.step_async(array[self._edges[k] : self._edges[k + 1]])

    def step_wait(self) -> VecEnvStepReturn:
        results = [part.step_wait() for part in self.parts]
        obs = np.concatenate([np.asarray(r[0])[:, self.columns] for r in results])
        rewards = np.concatenate([r[1] for r in results])
        dones = np.concatenate([r[2] for r in results])
        infos: list[dict[str, Any]] = []
        for r in results:
            for info in r[3]:
                if "terminal_observation" in info:
                    info["terminal_observation"] = info["terminal_observation"][self.columns]
                infos.append(info)
        return obs, rewards, dones, infos

    def action_masks(self) -> npt.NDArray[np.bool_]:
        """``(num_envs, 9)`` legal actions of every slot (sb3-contrib's MaskablePPO)."""
        return np.concatenate([part.action_masks() for part in self.parts])

    def close(self) -> None:
        for part in self.parts:
            part.close()

    def get_images(self) -> Sequence[npt.NDArray[np.uint8] | None]:
        return [image for part in self.parts for image in part.get_images()]
