"""A trained stable-baselines3 model as a policy of the project's protocol.

``PPOPolicy(env)`` loads the shipped PPO checkpoint of the first seed
(``training/checkpoints/ppo_seed0.zip``; the registry names every shipped one);
``PPOPolicy(env, path=...)`` another one, through the safe loader of
:mod:`cellular_ants_env.training.checkpoint` (no code from the file runs);
``PPOPolicy(env, model=...)`` wraps an SB3 model in memory. Actions are the deterministic ones.
Needs the ``[train]`` extra.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from cellular_ants_env.policies.base import ActArray, BasePolicy, ObsArray
from cellular_ants_env.training.shipped import shipped_checkpoint

#: The checkpoint ``PPOPolicy(env)`` loads: the shipped PPO of training seed 0.
SHIPPED = shipped_checkpoint("ppo", 0)


class PPOPolicy(BasePolicy):
    """A PPO checkpoint acting for every robot (one shared policy)."""

    name = "ppo"

    def __init__(
        self,
        env: Any,
        seed: int | None = None,
        *,
        path: str | Path | None = None,
        model: Any = None,
        fields: tuple[tuple[str, int], ...] | list[tuple[str, int]] | None = None,
    ) -> None:
        super().__init__(env, seed)
        self.model = model
        self._corner_cutting = bool(getattr(getattr(env, "config", None), "corner_cutting", True))
        if model is None:
            import torch

            from cellular_ants_env.training.checkpoint import read_policy

            network = read_policy(path if path is not None else SHIPPED)
            self._columns = network.check_fits(self.layout)  # the fields it was trained on, by name
            self._masked = network.masked  # MaskablePPO: choose among the moves the robot's masks allow
            self._net = network.module()
            self._torch = torch
        else:  # a model in memory reads ``fields`` (default: every field of the layout)
            self._columns = self.layout.columns(fields) if fields is not None else np.arange(self.layout.size)
            expected = len(self._columns)
            got = model.observation_space.shape
            if got != (expected,):
                raise ValueError(f"the model expects observations of shape {got}, this env gives ({expected},)")

    def act_batch(self, obs: ObsArray) -> ActArray:
        if self.model is not None:
            if type(self.model).__name__ == "MaskablePPO":  # sb3-contrib: among the allowed moves
                masks = self.layout.action_masks(obs, self._corner_cutting) > 0
                actions, _ = self.model.predict(obs[:, self._columns], deterministic=True, action_masks=masks)
                return actions.astype("int64").reshape(-1)
            actions, _ = self.model.predict(obs[:, self._columns], deterministic=True)
            return actions.astype("int64").reshape(-1)
        with self._torch.no_grad():
            logits = self._net(self._torch.as_tensor(obs[:, self._columns], dtype=self._torch.float32))
            if self._masked:
                allowed = self._torch.as_tensor(self.layout.action_masks(obs, self._corner_cutting) > 0)
                logits = logits.masked_fill(~allowed, float("-inf"))
        return logits.argmax(dim=-1).numpy().astype("int64").reshape(-1)
