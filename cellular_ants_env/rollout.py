"""Run one episode of a policy and record what evaluation needs, per subgroup.

``rollout(env, policy, seed)`` plays an episode to its end and returns an ``EpisodeRecord``:
the env's episode metrics plus, for each subgroup, its arrival steps, its communications (the
formation-control decisions of a policy that reports its rule families, such as
:class:`~cellular_ants_env.policies.CARulePolicy`), its line-formation deviation at every step
and the share of its moves that went onto pheromone.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import asdict, dataclass, field
from itertools import pairwise
from typing import Any

import numpy as np

from cellular_ants_env.env.parallel import CellularAntsEnv
from cellular_ants_env.policies.base import BasePolicy
from cellular_ants_env.policies.rules import FAMILY_NAMES, FORMATION
from cellular_ants_env.types import MOORE_OF_ACTION


@dataclass
class GroupRecord:
    """One subgroup's episode."""

    arrival_steps: list[int]  # per slot robot, -1 if it never arrived
    communications: int  # formation-control decisions of its robots
    families: dict[str, int]  # decisions per rule family
    formation: list[float]  # after each step: max deviation of neighbouring slots (0: in line), -1 before release
    moves: int = 0
    moves_onto_pheromone: int = 0

    @property
    def arrived_together(self) -> bool:
        return min(self.arrival_steps) >= 0 and len(set(self.arrival_steps)) == 1

    @property
    def trail_share(self) -> float:
        return self.moves_onto_pheromone / self.moves if self.moves else 0.0


@dataclass
class EpisodeRecord:
    scenario: str
    seed: int
    metrics: dict[str, Any]
    groups: list[GroupRecord] = field(default_factory=list)

    def as_dict(self) -> dict[str, Any]:
        out = asdict(self)
        for g, group in zip(out["groups"], self.groups):
            g["arrived_together"] = group.arrived_together
            g["trail_share"] = group.trail_share
        return out


def rollout(
    env: CellularAntsEnv,
    policy: BasePolicy,
    seed: int,
    on_step: Callable[[CellularAntsEnv], None] | None = None,
) -> EpisodeRecord:
    """Play one episode from ``env.reset(seed=seed)`` with ``policy`` (reset first);
    ``on_step(env)`` is called after the reset and after every step (e.g. to draw frames)."""
    observations, infos = env.reset(seed=seed)
    policy.reset()
    scenario = env.scenario
    n_groups, size = scenario.n_groups, scenario.group_size
    groups = [GroupRecord([-1] * size, 0, dict.fromkeys(FAMILY_NAMES, 0), []) for _ in range(n_groups)]
    pheromone = env.layout.slices["pheromone"]
    family = getattr(policy, "family", None)
    index = {agent: i for i, agent in enumerate(env.possible_agents)}
    if on_step is not None:
        on_step(env)
    while env.agents:
        live = {a: observations[a] for a in env.agents}
        actions = policy.act(live)
        for agent, action in actions.items():
            i = index[agent]
            group = groups[i // size]
            if family is not None and infos[agent]["cell"] is not None and not infos[agent]["arrived"]:
                code = int(family[i])
                group.families[FAMILY_NAMES[code]] += 1
                group.communications += code == FORMATION
            if action:
                group.moves += 1
                group.moves_onto_pheromone += bool(live[agent][pheromone][MOORE_OF_ACTION[action]] > 0)
        observations, _, _, _, step_infos = env.step(actions)
        infos.update(step_infos)
        _record_formation(env, groups)
        if on_step is not None:
            on_step(env)
    metrics = env.episode_metrics()
    arrivals = env.world.arrival_step[0]
    for g, group in enumerate(groups):
        group.arrival_steps = [int(arrivals[g * size + j]) for j in range(size)]
    return EpisodeRecord(scenario.name, seed, metrics, groups)


def _record_formation(env: CellularAntsEnv, groups: list[GroupRecord]) -> None:
    """Each group's max neighbour deviation (Chebyshev distances to the nests) this step."""
    world = env.world
    size = env.scenario.group_size
    remaining = np.abs(world.points[1, 0] - world.points[0, 0]).max(axis=1)
    status = world.status[0]
    slot_of = world.slot[0]
    for g, group in enumerate(groups):
        robots = np.arange(g * size, (g + 1) * size)
        by_slot = robots[np.argsort(slot_of[robots])]
        released = status[by_slot] != 0
        if not released.any():
            group.formation.append(-1.0)  # nobody of the group on the grid yet
            continue
        worst = 0.0
        for a, b in pairwise(by_slot):
            both_arrived = status[a] == 2 and status[b] == 2
            if status[a] != 0 and status[b] != 0 and not both_arrived:
                worst = max(worst, float(abs(remaining[a] - remaining[b])))
        group.formation.append(worst)
