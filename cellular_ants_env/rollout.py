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
from typing import Any

from cellular_ants_env.env.parallel import CellularAntsEnv
from cellular_ants_env.policies.base import BasePolicy, ReportsRuleFamilies
from cellular_ants_env.policies.rules import FAMILY_NAMES
from cellular_ants_env.render.replay import ReplayRecorder
from cellular_ants_env.types import MOORE_OF_ACTION


@dataclass
class GroupRecord:
    """One subgroup's episode."""

    arrival_steps: list[int]  # per slot robot, -1 if it never arrived
    communications: int  # formation-control decisions of its robots
    families: dict[str, int]  # decisions per rule family
    formation: list[float]  # after each step: the largest formation-pair deviation (0: in line), -1 before release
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
    on_infos: Callable[[dict[str, dict[str, Any]]], None] | None = None,
) -> EpisodeRecord:
    """Play one episode from ``env.reset(seed=seed)`` with ``policy`` (reset first);
    ``on_step(env)`` is called after the reset and after every step (e.g. to draw frames),
    ``on_infos(infos)`` just before it with the reset's or the step's infos."""
    observations, infos = env.reset(seed=seed)
    if on_infos is not None:
        on_infos(infos)
    policy.reset()
    scenario = env.scenario
    n_groups, size = scenario.n_groups, scenario.group_size
    groups = [GroupRecord([-1] * size, 0, dict.fromkeys(FAMILY_NAMES, 0), []) for _ in range(n_groups)]
    pheromone = env.layout.slices["pheromone"]
    reporter = policy if isinstance(policy, ReportsRuleFamilies) else None
    index = {agent: i for i, agent in enumerate(env.possible_agents)}
    if on_step is not None:
        on_step(env)
    while env.agents:
        live = {a: observations[a] for a in env.agents}
        actions = policy.act(live)
        families = reporter.families() if reporter is not None else {}
        for agent, action in actions.items():
            group = groups[index[agent] // size]
            if reporter is not None and not infos[agent]["waiting"] and not infos[agent]["arrived"]:
                family = families[agent]
                group.families[family] += 1
                group.communications += family == "formation"
            if action:
                group.moves += 1
                group.moves_onto_pheromone += bool(live[agent][pheromone][MOORE_OF_ACTION[action]] > 0)
        observations, _, _, _, step_infos = env.step(actions)
        if on_infos is not None:
            on_infos(step_infos)
        infos.update(step_infos)
        for group, deviation in zip(groups, env.formation_deviation()):
            group.formation.append(deviation)
        if on_step is not None:
            on_step(env)
    metrics = env.episode_metrics()
    arrivals = env.arrival_steps()
    for g, group in enumerate(groups):
        group.arrival_steps = arrivals[g * size : (g + 1) * size]
    return EpisodeRecord(scenario.name, seed, metrics, groups)


def replay_episode(
    env: CellularAntsEnv, policy: BasePolicy, seed: int, title: str | None = None
) -> tuple[ReplayRecorder, EpisodeRecord]:
    """Play one episode as :func:`rollout` does, keeping every frame for an HTML replay; returns
    the ``render.replay.ReplayRecorder`` (``save(path, record.metrics)`` writes the page) and
    the record."""
    recorder = ReplayRecorder(env, title=title)
    infos: list[dict[str, dict[str, Any]]] = []
    record = rollout(env, policy, seed, on_step=lambda _env: recorder.capture(infos[-1]), on_infos=infos.append)
    return recorder, record
