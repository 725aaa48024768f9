"""A trained stable-baselines3 model as a policy of the project's protocol.

``PPOPolicy(env)`` loads the shipped checkpoint (``training/checkpoints/ppo.zip``);
``PPOPolicy(env, path=...)`` another one; ``PPOPolicy(env, model=...)`` wraps a model in memory.
Actions are the model's deterministic ones. Needs the ``[train]`` extra.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

from cellular_ants_env.policies.base import ActArray, BasePolicy, ObsArray

SHIPPED = Path(__file__).resolve().parent / "checkpoints" / "ppo.zip"


class PPOPolicy(BasePolicy):
    """A PPO checkpoint acting for every robot (one shared policy)."""

    name = "ppo"

    def __init__(self, env: Any, seed: int | None = None, *, path: str | Path | None = None, model: Any = None) -> None:
        super().__init__(env, seed)
        if model is None:
            checkpoint = Path(path) if path is not None else SHIPPED
            if not checkpoint.is_file():
                raise ValueError(f"PPO checkpoint {str(checkpoint)!r} is not a file")
            try:
                from stable_baselines3 import PPO
            except ImportError:
                raise ImportError("PPOPolicy needs stable-baselines3: pip install 'cellular-ants-env[train]'") from None
            model = PPO.load(checkpoint, device="cpu")
        expected = self.layout.size
        got = model.observation_space.shape
        if got != (expected,):
            raise ValueError(f"the checkpoint expects observations of shape {got}, this env gives ({expected},)")
        self.model = model

    def act_batch(self, obs: ObsArray) -> ActArray:
        actions, _ = self.model.predict(obs, deterministic=True)
        return actions.astype("int64").reshape(-1)


def ppo_policy(env: Any, seed: int | None = None) -> PPOPolicy:
    """Factory of the shipped checkpoint (the ``"ppo"`` policy name)."""
    return PPOPolicy(env, seed=seed)
