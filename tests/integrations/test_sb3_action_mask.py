"""PettingZoo's SB3 action-mask recipe, as its tutorial writes it for classic games, on our AEC
form with ``observation_format="dict"``: one MaskablePPO plays every robot's turn, reading the
mask from the observation; no move it picks is one the mask forbids."""

from __future__ import annotations

from typing import Any

import numpy as np
import pytest

import cellular_ants_env as ca

SMALL = ca.Scenario.from_ascii("S.S.S\n.....\n..#..\n.....\nN.N.N", n_groups=1, max_steps=30)


def masked_single_agent_env() -> Any:
    """The recipe's wrapper: the AEC env seen as one agent whose turn it is (also a
    ``gymnasium.Env``: Gymnasium 1's wrappers, ``ActionMasker`` among them, refuse anything else)."""
    import gymnasium
    from pettingzoo.utils import BaseWrapper

    class ActionMaskWrapper(BaseWrapper, gymnasium.Env):  # type: ignore[type-arg,misc]
        forbidden = 0
        moves = 0

        def reset(self, seed: Any = None, options: Any = None) -> Any:
            super().reset(seed, options)
            self.observation_space = super().observation_space(self.possible_agents[0])["observation"]
            self.action_space = super().action_space(self.possible_agents[0])
            return self.observe(self.agent_selection), {}

        def step(self, action: Any) -> Any:
            agent = self.agent_selection
            if not (self.terminations[agent] or self.truncations[agent]):
                self.moves += 1
                self.forbidden += int(self.action_mask()[int(action)] == 0)
            super().step(action)
            nxt = self.agent_selection
            return (
                self.observe(nxt),
                self._cumulative_rewards[agent],
                self.terminations[agent],
                self.truncations[agent],
                self.infos[agent],
            )

        def observe(self, agent: str) -> Any:
            return super().observe(agent)["observation"]

        def action_mask(self) -> Any:
            return super().observe(self.agent_selection)["action_mask"]

    return ActionMaskWrapper(ca.env(SMALL, observation_format="dict"))


@pytest.mark.slow  # a short MaskablePPO run, a few seconds
def test_maskable_ppo_through_the_recipe_never_picks_a_masked_move() -> None:
    pytest.importorskip("sb3_contrib")
    import torch
    from sb3_contrib import MaskablePPO
    from sb3_contrib.common.wrappers import ActionMasker
    from stable_baselines3 import PPO

    torch.set_num_threads(1)
    env = masked_single_agent_env()
    env.reset(seed=0)
    masked = ActionMasker(env, lambda e: e.action_mask())
    MaskablePPO("MlpPolicy", masked, n_steps=256, batch_size=64, n_epochs=1, seed=0).learn(512)
    assert env.moves >= 512 * 0.9 and env.forbidden == 0
    # the same recipe without the mask: the count is not zero by construction
    plain = masked_single_agent_env()
    plain.reset(seed=0)
    PPO("MlpPolicy", plain, n_steps=256, batch_size=64, n_epochs=1, seed=0).learn(512)
    assert plain.forbidden > 0 and np.isfinite(plain.forbidden)
