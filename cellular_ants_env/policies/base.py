"""The policy protocol shared by every policy in the project, and two simple policies.

A policy is built from the env it will act in (``Policy(env)``: the env gives it the
observation layout and the action space) and sees observations only. ``act`` maps a dict of
observations to a dict of actions; ``act_batch`` does the same for an ``(K, D)`` array;
``predict`` has the stable-baselines3 shape; ``reset`` is called at every episode start.
"""

from __future__ import annotations

from typing import Any, Protocol, runtime_checkable

import numpy as np
import numpy.typing as npt

from cellular_ants_env.layout import ObservationLayout
from cellular_ants_env.types import ACTION_OF_MOORE, N_ACTIONS, moore_index

ObsArray = npt.NDArray[np.float32]
ActArray = npt.NDArray[np.int64]


@runtime_checkable
class Policy(Protocol):
    """What evaluation code relies on."""

    def reset(self) -> None: ...

    def act(self, observations: dict[str, ObsArray]) -> dict[str, int]: ...


@runtime_checkable
class ReportsRuleFamilies(Protocol):
    """A policy that reports which rule family decided each agent's last action (e.g. the CA
    rules: ``"none"``, ``"avoidance"``, ``"pheromone"``, ``"formation"``; see
    :data:`~cellular_ants_env.policies.rules.FAMILY_NAMES`). The rollout counts them per
    subgroup; ``"formation"`` decisions are the robots' communications."""

    def families(self) -> dict[str, str]: ...


def observation_vector(observation: Any) -> Any:
    """The observation vector of an observation in either of the env's formats."""
    return observation["observation"] if isinstance(observation, dict) else observation


class BasePolicy:
    """Shared plumbing: dict <-> batch conversion and the SB3-style ``predict``."""

    name = "base"

    def __init__(self, env: Any, seed: int | None = None) -> None:
        layout = getattr(env, "layout", None)
        if not isinstance(layout, ObservationLayout):
            raise ValueError(
                f"{type(self).__name__} needs a cellular-ants env (with .layout), got {type(env).__name__}"
            )
        self.layout = layout
        self.seed = seed
        self.rng = np.random.default_rng(seed)

    def reset(self) -> None:
        """Start of an episode: restart the random stream."""
        self.rng = np.random.default_rng(self.seed)

    def act_batch(self, obs: ObsArray) -> ActArray:
        raise NotImplementedError

    def act(self, observations: dict[str, ObsArray]) -> dict[str, int]:
        if not observations:
            return {}
        names = list(observations)
        batch = np.stack([observation_vector(observations[a]) for a in names])
        return dict(zip(names, self.act_batch(batch).tolist()))

    def predict(
        self, observation: ObsArray, state: Any = None, episode_start: Any = None, deterministic: bool = True
    ) -> tuple[ActArray, Any]:
        """SB3-style: ``observation`` is ``(D,)`` or ``(K, D)``; returns ``(actions, state)``."""
        obs = np.asarray(observation, dtype=np.float32)
        single = obs.ndim == 1
        actions = self.act_batch(obs[None] if single else obs)
        return (actions[0] if single else actions), state


class RandomPolicy(BasePolicy):
    """Uniformly random actions from a seeded generator."""

    name = "random"

    def act_batch(self, obs: ObsArray) -> ActArray:
        return self.rng.integers(0, N_ACTIONS, size=len(obs), dtype=np.int64)


class GreedyPolicy(BasePolicy):
    """Straight toward the nest, no avoidance: the floor any planner must beat."""

    name = "greedy"

    def act_batch(self, obs: ObsArray) -> ActArray:
        step = np.sign(self.layout.get(obs, "to_nest")).astype(np.int64)  # (K, 2)
        return ACTION_OF_MOORE[moore_index(step)]
