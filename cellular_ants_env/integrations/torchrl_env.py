"""Cellular ants as a batched TorchRL env: ``n_envs`` environments stepped as one, tensors only.

TorchRL's ``PettingZooWrapper`` steps one ParallelEnv through its dicts (234 env-steps/s on
``paper_rect`` here, ``benchmarks/interop_throughput.py``). :class:`CellularAntsTorchEnv` talks
to the batched simulation directly, as ``CellularAntsVecEnv`` does for SB3, and lays its
tensordicts out as TorchRL's multi-agent envs do (VMAS's layout: one group):

* ``("robot", "observation")`` ``(n_envs, N, D)`` float32, the env's observation vectors;
  ``("robot", "action_mask")`` ``(n_envs, N, 9)`` bool, the infos' masks;
* ``"state"`` ``(n_envs, S)`` float32, the global state (``state_format="global"``: every
  observation follows from it), for a centralised critic;
* ``("robot", "action")`` ``(n_envs, N)`` int64 in 0..8; ``("robot", "reward")``
  ``(n_envs, N, 1)``;
* ``"done"``, ``"terminated"`` (every robot home) and ``"truncated"`` (``max_cycles``),
  ``(n_envs, 1)``, per environment: a robot that has not been released or has arrived stays
  in its slot in an absorbing state (its observation says so, its reward is 0, its action is
  ignored), as in ``CellularAntsVecEnv``.

An environment whose episode ended is reset when TorchRL asks (``"_reset"``, as its collectors
and ``rollout`` do), a new map for a family; the others go on. Needs the ``integrations``
extra (torchrl).

    from cellular_ants_env.integrations.torchrl_env import CellularAntsTorchEnv
    env = CellularAntsTorchEnv("mazes", n_envs=32, seed=0)
    rollout = env.rollout(100, break_when_any_done=False)
"""

from __future__ import annotations

from typing import Any

import numpy as np
import torch
from tensordict import TensorDict, TensorDictBase
from torchrl.data import Bounded, Categorical, Composite, Unbounded
from torchrl.envs import EnvBase

from cellular_ants_env.backends import batched_backend, make_backend
from cellular_ants_env.core.scenario import MAX_STEPS, Scenario
from cellular_ants_env.env.setup import ScenarioSource, parse_options
from cellular_ants_env.errors import check_flag, check_int
from cellular_ants_env.layout import MASK_ROWS, mask_bits
from cellular_ants_env.types import N_ACTIONS

#: Most environments one TorchRL env batches.
MAX_ENVS = 65_536
#: ``MASK_TABLE[bits]``: the bool action mask of a bit set (``layout.mask_bits``).
MASK_TABLE = torch.as_tensor(np.array(MASK_ROWS, dtype=bool))


class CellularAntsTorchEnv(EnvBase):
    """``n_envs`` batched environments of ``scenario`` as one TorchRL env (see the module doc).

    Args:
        scenario: a preset, a family (a new training map at every reset of an environment), a
            ``Scenario`` or a list of them (all of one size and team).
        n_envs: environments batched.
        max_cycles: steps before truncation (default: the scenario's ``max_steps``).
        seed: seeds the draws of the family's maps (``set_seed`` reseeds).
        device: the tensors' device.
        state: put the global state in every tensordict as ``"state"`` (``False``: leave it out,
            for a critic that reads the observations).
        **overrides: any other ``parallel_env`` option (``radio_range``, ``rewards``, ...; the
            state is always the global one).
    """

    def __init__(
        self,
        scenario: str | Scenario | list[str | Scenario] = "paper_rect",
        n_envs: int = 16,
        max_cycles: int | None = None,
        seed: int | None = None,
        device: Any = "cpu",
        state: bool = True,
        **overrides: Any,
    ) -> None:
        n_envs = check_int("n_envs", n_envs, minimum=1, maximum=MAX_ENVS)
        if seed is not None:
            check_int("seed", seed, minimum=0)
        backend = batched_backend(overrides.pop("backend", "grid"), "CellularAntsTorchEnv")
        for name, allowed in (("observation_format", "box"), ("on_arrival", "stay"), ("state_format", "global")):
            if overrides.get(name, allowed) != allowed:
                raise ValueError(
                    f"{name}: CellularAntsTorchEnv gives tensors of every robot until its episode ends "
                    f"(allowed: {allowed!r}); got {overrides[name]!r}"
                )
        overrides["state_format"] = "global"
        config, scenario_overrides = parse_options(backend, max_cycles, overrides)
        self.source = ScenarioSource.of(scenario, scenario_overrides)
        self._rng = np.random.default_rng(seed)
        self.scenarios = [self.source.draw(self._rng) for _ in range(n_envs)]
        self.sim = make_backend(self.scenarios, config)
        self._corner_cutting = config.corner_cutting
        self.n_envs, self.n_robots = n_envs, self.sim.n_robots
        self.with_state = check_flag("state", state)
        self.layout, self.state_layout = self.sim.layout, self.sim.state_layout
        super().__init__(device=device, batch_size=torch.Size([n_envs]))
        #: the one group, as TorchRL's multi-agent wrappers name theirs
        self.group_map = {"robot": [f"robot_{i}" for i in range(self.n_robots)]}
        self._make_specs()

    def _make_specs(self) -> None:
        b, n = self.n_envs, self.n_robots
        low, high = self.layout.bounds()
        s_low, s_high = self.state_layout.bounds(MAX_STEPS)
        robots = (b, n)
        observation_spec = Composite(
            robot=Composite(
                observation=Bounded(
                    torch.as_tensor(low).expand(*robots, -1).clone(),
                    torch.as_tensor(high).expand(*robots, -1).clone(),
                    dtype=torch.float32,
                ),
                action_mask=Categorical(2, shape=(*robots, N_ACTIONS), dtype=torch.bool),
                shape=robots,
            ),
            shape=(b,),
        )
        if self.with_state:
            observation_spec["state"] = Bounded(
                torch.as_tensor(s_low).expand(b, -1).clone(),
                torch.as_tensor(s_high).expand(b, -1).clone(),
                dtype=torch.float32,
            )
        self.observation_spec = observation_spec
        self.action_spec = Composite(
            robot=Composite(action=Categorical(N_ACTIONS, shape=robots, dtype=torch.int64), shape=robots),
            shape=(b,),
        )
        self.reward_spec = Composite(
            robot=Composite(reward=Unbounded(shape=(*robots, 1), dtype=torch.float32), shape=robots), shape=(b,)
        )
        flag = Categorical(2, shape=(b, 1), dtype=torch.bool)
        self.done_spec = Composite(done=flag, terminated=flag.clone(), truncated=flag.clone(), shape=(b,))

    # ------------------------------------------------------------------ EnvBase
    def _set_seed(self, seed: int | None) -> None:
        self._rng = np.random.default_rng(seed)

    def _observe(self, obs: np.ndarray, bits: np.ndarray | None) -> TensorDict:
        """The observation part of a tensordict from ``(n_envs, N, D)`` observations."""
        flat = obs.reshape(self.n_envs * self.n_robots, -1)
        if bits is None:
            bits = mask_bits(self.layout.action_masks(flat, self._corner_cutting))
        masks = MASK_TABLE[torch.as_tensor(bits.reshape(self.n_envs, self.n_robots))]
        robots = TensorDict(
            {"observation": torch.as_tensor(obs), "action_mask": masks},
            batch_size=(self.n_envs, self.n_robots),
        )
        out = TensorDict({"robot": robots}, batch_size=(self.n_envs,))
        if self.with_state:
            out["state"] = torch.as_tensor(self.sim.global_states())
        return out

    def _reset(self, tensordict: TensorDictBase | None = None, **kwargs: Any) -> TensorDictBase:
        which = None if tensordict is None else tensordict.get("_reset", None)
        envs = (
            list(range(self.n_envs)) if which is None else torch.nonzero(which.reshape(self.n_envs)).flatten().tolist()
        )
        fresh = [self.source.draw(self._rng) for _ in envs]
        for b, scenario in zip(envs, fresh):
            self.scenarios[b] = scenario
        self.sim.reseed(self._rng)
        obs = self.sim.reset(self.scenarios) if len(envs) == self.n_envs else self.sim.reset_envs(envs, fresh)
        out = self._observe(obs, None)
        flags = torch.zeros((self.n_envs, 1), dtype=torch.bool)
        out.update({"done": flags, "terminated": flags.clone(), "truncated": flags.clone()})
        return out

    def _step(self, tensordict: TensorDictBase) -> TensorDictBase:
        actions = tensordict.get(("robot", "action")).reshape(self.n_envs, self.n_robots)
        chosen = actions.detach().cpu().numpy().astype(np.int64)
        if chosen.min() < 0 or chosen.max() >= N_ACTIONS:
            raise ValueError(f"actions must be integers in 0..{N_ACTIONS - 1}, got {chosen.min()}..{chosen.max()}")
        result = self.sim.step(chosen)
        out = self._observe(result.observations, result.action_mask_bits)
        done = torch.tensor(result.done).reshape(self.n_envs, 1)
        success = torch.zeros_like(done)
        for b in np.flatnonzero(result.done).tolist():
            success[b, 0] = bool(self.sim.episode_metrics(b)["success"])
        rewards = torch.as_tensor(result.rewards.astype(np.float32)).unsqueeze(-1)
        out.set(("robot", "reward"), rewards)
        out.update({"done": done, "terminated": success, "truncated": done & ~success})
        return out

    def episode_metrics(self, b: int) -> dict[str, Any]:
        """Environment ``b``'s episode metrics so far (as ``ParallelEnv.episode_metrics``)."""
        return self.sim.episode_metrics(b)
