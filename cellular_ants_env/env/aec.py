"""The AEC form of the env, native: agents act in turn over one ``CellularAntsEnv``.

It behaves as PettingZoo's ``OrderEnforcingWrapper(parallel_to_aec(parallel_env))`` does, turn
by turn (the same observations, rewards, terminations, truncations and infos from ``last()``,
the same agent order, dead steps and reward clearing; ``tests/env/test_aec.py`` holds the two
to it on random episodes), without the wrapper chain: each turn is a few attribute writes,
and the ParallelEnv steps once per cycle, when the last live agent has acted. As with the
converted form, ``unwrapped`` is the ParallelEnv (its ``episode_metrics()`` and the rest).
"""

from __future__ import annotations

from typing import Any

import numpy as np
from gymnasium import spaces
from pettingzoo import AECEnv

from cellular_ants_env.env.parallel import CellularAntsEnv


class CellularAntsAECEnv(AECEnv[str, Any, int | None]):
    """Agents of a :class:`CellularAntsEnv` acting one at a time (PettingZoo's AEC API)."""

    def __init__(self, parallel: CellularAntsEnv) -> None:
        super().__init__()
        self._parallel = parallel
        self.metadata = {**parallel.metadata, "is_parallelizable": True}
        self.render_mode = parallel.render_mode
        self.possible_agents = parallel.possible_agents
        self._reset_done = False

    # -- spaces and what the ParallelEnv offers
    def observation_space(self, agent: str) -> spaces.Space[Any]:
        return self._parallel.observation_space(agent)

    def action_space(self, agent: str) -> spaces.Space[Any]:
        return self._parallel.action_space(agent)

    @property
    def state_space(self) -> spaces.Box:
        return self._parallel.state_space

    def state(self) -> np.ndarray:
        return self._parallel.state()

    @property
    def unwrapped(self) -> Any:  # the ParallelEnv, as with PettingZoo's conversion
        return self._parallel

    def episode_metrics(self) -> dict[str, Any]:
        """The ParallelEnv's episode metrics (see :meth:`CellularAntsEnv.episode_metrics`)."""
        return self._parallel.episode_metrics()

    def render(self) -> Any:
        return self._parallel.render()

    def close(self) -> None:
        self._parallel.close()

    # -- the AEC API
    def reset(self, seed: int | None = None, options: dict[str, Any] | None = None) -> None:
        self._observations, infos = self._parallel.reset(seed=seed, options=options)
        self.agents = list(self._parallel.agents)
        self._order = list(self.agents)
        self._turn = 0
        self._actions: dict[str, int | None] = dict.fromkeys(self.agents)
        self.agent_selection = self._order[0]
        self.terminations = dict.fromkeys(self.agents, False)
        self.truncations = dict.fromkeys(self.agents, False)
        self.rewards = dict.fromkeys(self.agents, 0)
        self._cumulative_rewards = dict.fromkeys(self.agents, 0)
        self.infos = dict(infos)
        self._skip_agent_selection = None
        self._reset_done = True

    def observe(self, agent: str) -> Any:
        self._check_reset("observe")
        return self._observations[agent]

    def last(self, observe: bool = True) -> tuple[Any, float, bool, bool, dict[str, Any]]:
        self._check_reset("last")
        agent = self.agent_selection
        return (
            self._observations[agent] if observe else None,
            self._cumulative_rewards[agent],
            self.terminations[agent],
            self.truncations[agent],
            self.infos[agent],
        )

    def step(self, action: int | None) -> None:
        self._check_reset("step")
        agent = self.agent_selection
        if self.terminations[agent] or self.truncations[agent]:
            del self._actions[agent]
            self._was_dead_step(action)
            return
        self._actions[agent] = action
        if self._turn == len(self._order) - 1:  # the cycle's last agent: the ParallelEnv steps
            observations, rewards, terminations, truncations, infos = self._parallel.step(self._actions)
            self._observations = dict(observations)
            self.terminations = dict(terminations)
            self.truncations = dict(truncations)
            self.infos = dict(infos)
            self.rewards = dict(rewards)
            self._cumulative_rewards = dict(rewards)
            live = self._parallel.agents
            alive = set(live)
            self.agents = list(live) + sorted((a for a in observations if a not in alive), key=str)
            if live:
                self._order = list(live)
                self._turn = 0
                self.agent_selection = self._order[0]
            self._deads_step_first()
        else:
            if self._turn == 0:
                self._clear_rewards()
            self._turn += 1
            self.agent_selection = self._order[self._turn]

    def _check_reset(self, what: str) -> None:
        if not self._reset_done:
            raise RuntimeError(f"{what}() called before reset(); call env.reset() first")
