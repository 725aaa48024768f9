"""A trained stable-baselines3 model as a policy of the project's protocol.

``PPOPolicy(env)`` loads the shipped PPO checkpoint of the first seed
(``training/checkpoints/ppo_seed0.zip``; the registry names every shipped one);
``PPOPolicy(env, path=...)`` another one, through the safe loader of
:mod:`cellular_ants_env.training.checkpoint` (no code from the file runs);
``PPOPolicy(env, model=...)`` wraps an SB3 model in memory. Actions are the deterministic ones.
:class:`RecurrentPolicy` acts with a recurrent actor (:mod:`cellular_ants_env.training.recurrent`),
keeping each robot's memory; :func:`load_policy` builds whichever of the two a checkpoint holds.
Needs the ``[train]`` extra (the recurrent policy itself runs on numpy).
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt

from cellular_ants_env.policies.base import ActArray, BasePolicy, ObsArray, observation_vector
from cellular_ants_env.training.recurrent import RecurrentNetwork, read_recurrent
from cellular_ants_env.training.shipped import shipped_checkpoint

#: The checkpoint ``PPOPolicy(env)`` loads: the shipped PPO of training seed 0.
SHIPPED = shipped_checkpoint("ppo", 0)


def corner_cutting(env: Any) -> bool:
    """Whether ``env`` lets a diagonal move pass between two obstacle cells (its masks say so)."""
    return bool(getattr(getattr(env, "config", None), "corner_cutting", True))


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
        network: Any = None,
    ) -> None:
        super().__init__(env, seed)
        self.model = model
        self._corner_cutting = corner_cutting(env)
        if model is None:
            import torch

            from cellular_ants_env.training.checkpoint import read_policy

            if network is None:
                network = read_policy(path if path is not None else SHIPPED)
            if isinstance(network, RecurrentNetwork):
                raise ValueError(f"{network.path} holds a recurrent actor: load it with RecurrentPolicy or load_policy")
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


class RecurrentPolicy(BasePolicy):
    """A recurrent actor acting for every robot, each with a memory of its own: zeros until
    the robot is released (its ``waiting`` field is set), then carried from step to step;
    ``reset`` forgets every memory. It acts through ``act`` (the robots' names carry their
    memories) or ``predict`` (the memories passed in and out, as SB3's recurrent policies do),
    choosing the highest-scoring move among those the masks allow."""

    name = "imitation_gru"

    def __init__(
        self, env: Any, seed: int | None = None, *, path: str | Path | None = None, network: Any = None
    ) -> None:
        super().__init__(env, seed)
        if network is None:
            if path is None:
                raise ValueError("RecurrentPolicy needs path= (a recurrent checkpoint) or network=")
            network = read_recurrent(path)
        if not isinstance(network, RecurrentNetwork):
            raise ValueError(f"network must be a RecurrentNetwork, got {type(network).__name__}")
        self.network = network
        self._columns = network.check_fits(self.layout)
        self._waiting = self.layout.slices["waiting"]
        self._corner_cutting = corner_cutting(env)
        self._memory: dict[str, npt.NDArray[np.float32]] = {}

    def reset(self) -> None:
        super().reset()
        self._memory = {}

    def step_memories(self, obs: ObsArray, memory: npt.NDArray[np.float32]) -> tuple[ActArray, npt.NDArray[np.float32]]:
        """The moves for observations ``obs`` ``(K, D)`` of robots with memories ``memory``
        ``(K, hidden)``, and their new memories (zeros for robots not yet released)."""
        obs = np.asarray(obs, dtype=np.float32)
        logits, memory = self.network.step(obs[:, self._columns], np.asarray(memory, dtype=np.float32))
        memory[obs[:, self._waiting][:, 0] != 0] = 0.0  # a robot keeps no memory before its release
        if self.network.masked:
            allowed = self.layout.action_masks(obs, self._corner_cutting) > 0
            logits = np.where(allowed, logits, -np.inf)
        return np.argmax(logits, axis=1).astype(np.int64), memory

    def act(self, observations: dict[str, ObsArray]) -> dict[str, int]:
        if not observations:
            return {}
        names = list(observations)
        obs = np.stack([observation_vector(observations[a]) for a in names])
        zero = self.network.initial(1)[0]
        moves, memory = self.step_memories(obs, np.stack([self._memory.get(a, zero) for a in names]))
        for a, row in zip(names, memory, strict=True):
            self._memory[a] = row
        return dict(zip(names, moves.tolist(), strict=True))

    def predict(
        self, observation: ObsArray, state: Any = None, episode_start: Any = None, deterministic: bool = True
    ) -> tuple[ActArray, Any]:
        """SB3's recurrent form: ``observation`` ``(K, D)`` (or ``(D,)``), ``state`` the ``(K,
        hidden)`` memories the last call returned (None: zeros), ``episode_start`` ``(K,)`` true
        where an episode begins (those memories start from zero). Returns the moves and the new
        memories; the policy keeps nothing between these calls."""
        obs = np.asarray(observation, dtype=np.float32)
        single = obs.ndim == 1
        batch = obs[None] if single else obs
        memory = self.network.initial(len(batch)) if state is None else np.array(state, dtype=np.float32)
        if memory.shape != (len(batch), self.network.hidden):
            raise ValueError(f"state must have shape ({len(batch)}, {self.network.hidden}), got {memory.shape}")
        if episode_start is not None:
            memory[np.asarray(episode_start, dtype=bool).reshape(-1)] = 0.0
        moves, memory = self.step_memories(batch, memory)
        return (moves[0] if single else moves), memory

    def act_batch(self, obs: ObsArray) -> ActArray:
        raise TypeError(
            "a recurrent policy acts through act(observations), whose robots' names carry their memories, "
            "or predict(observation, state), which takes the memories and gives them back"
        )


def load_policy(env: Any, path: str | Path, seed: int | None = None) -> BasePolicy:
    """The policy of checkpoint ``path``: a :class:`RecurrentPolicy` for a recurrent actor, a
    :class:`PPOPolicy` for an SB3 or RLlib MLP actor (each read safely)."""
    from cellular_ants_env.training.checkpoint import read_policy

    network = read_policy(path)
    if isinstance(network, RecurrentNetwork):
        return RecurrentPolicy(env, seed=seed, network=network)
    return PPOPolicy(env, seed=seed, path=path, network=network)
