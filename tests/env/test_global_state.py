"""``state_format="global"``: a state vector from which every robot's observation follows.

The derivation below rebuilds a CA world from nothing but the state vector (and the env's
``radio_range``) and hands it to the loop reference of the observer: if the state lacked
anything an observation is made of, the observations would differ.
"""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np
import pytest

import cellular_ants_env as ca
from cellular_ants_env.core.observe import observe_reference
from cellular_ants_env.core.world import FRAME, NEST, ROBOT, WALL
from cellular_ants_env.layout import STATE_PLANES, ObservationLayout, StateLayout
from cellular_ants_env.policies import CARulePolicy
from cellular_ants_env.types import ACTION_OF_MOORE, ACTIVE, ARRIVED, MOVES, WAITING, moore_index, paper_cell_codes


def world_from_state(state: np.ndarray, layout: StateLayout) -> SimpleNamespace:
    """A stand-in for ``World`` (the attributes ``observe_reference`` reads), from the state alone."""
    h, w, n, levels = layout.height, layout.width, layout.n_robots, layout.levels
    hp, wp = h + 2, w + 2
    code = np.full((hp, wp), FRAME, dtype=np.int64)
    code[1:-1, 1:-1] = 0
    code[1:-1, 1:-1] |= np.where(layout.plane(state, "obstacle") > 0.5, WALL, 0)
    code[1:-1, 1:-1] |= np.where(layout.plane(state, "robot") > 0.5, ROBOT, 0)
    code[1:-1, 1:-1] |= np.where(layout.plane(state, "nest") > 0.5, NEST, 0)
    t = int(state[0])
    level = layout.plane(state, "pheromone").astype(np.int64)
    deposit = np.full((hp, wp), t - 10 * (levels + 1), dtype=np.int64)  # never marked: level 0
    deposit[1:-1, 1:-1] = np.where(level > 0, t - (levels - level), deposit[1:-1, 1:-1])  # period 1

    def flat(name: str) -> np.ndarray:
        rc = layout.robots(state, name).astype(np.int64)
        return ((rc[:, 0] + 1) * wp + rc[:, 1] + 1)[None]

    waiting = layout.robots(state, "waiting")[:, 0] > 0.5
    arrived = layout.robots(state, "arrived")[:, 0] > 0.5
    heading = ACTION_OF_MOORE[moore_index(layout.robots(state, "heading").astype(np.int64))]
    neighbour = np.concatenate([layout.robots(state, "left"), layout.robots(state, "right")], axis=1)
    return SimpleNamespace(
        batch=1,
        n_robots=n,
        padded_height=hp,
        padded_width=wp,
        cells_per_grid=hp * wp,
        code=code.reshape(-1),
        deposit=deposit.reshape(-1),
        t=np.array([t]),
        levels=levels,
        period=1,
        position=flat("cell"),
        nest=flat("nest"),
        start=flat("start"),
        status=np.where(waiting, WAITING, np.where(arrived, ARRIVED, ACTIVE))[None],
        heading=heading[None],
        neighbour=neighbour.astype(np.int64)[None],
        slot=layout.robots(state, "slot_offset")[:, 0][None],
        group_size=1,  # slot - (1 - 1) / 2 is the slot offset itself
    )


def observations_from_state(env: ca.CellularAntsEnv, state: np.ndarray) -> np.ndarray:
    layout: ObservationLayout = env.layout
    world = world_from_state(state, env.simulation.state_layout)
    return observe_reference(world, layout, env.config.radio_range)[0]  # type: ignore[arg-type]


def play(env: ca.CellularAntsEnv, seed: int, policy: str) -> int:
    """Step ``env`` to the end; at every step check each observation against the state's. Returns
    the steps checked."""
    observations, _ = env.reset(seed=seed)
    rng = np.random.default_rng(seed)
    rules = CARulePolicy(env, seed=seed)
    rules.reset()
    steps = 0
    while env.agents:
        state = env.state()
        assert state.dtype == np.float32 and env.state_space.contains(state)
        derived = observations_from_state(env, state)
        for agent, obs in observations.items():
            np.testing.assert_array_equal(
                derived[env.possible_agents.index(agent)], obs, err_msg=f"{agent} step {steps}"
            )
        if policy == "random":
            actions = {a: int(rng.integers(0, 9)) for a in env.agents}
        else:
            actions = rules.act(observations)
        observations, *_ = env.step(actions)
        steps += 1
    return steps


@pytest.mark.parametrize(
    ("scenario", "overrides", "policy"),
    [
        ("paper_rect", {}, "rules"),
        ("paper_dynamic", {"radio_range": 3}, "rules"),  # moving obstacles, neighbours out of range
        ("moving/3", {}, "random"),
        ("teams/2", {"on_arrival": "leave"}, "rules"),  # another team size; arrived robots leave
        ("mazes/5", {"corner_cutting": False, "radio_range": 2}, "random"),
        ("rects/1000007", {}, "rules"),  # a held-out map
    ],
)
def test_every_observation_follows_from_the_global_state(scenario: str, overrides: dict, policy: str) -> None:
    env = ca.parallel_env(scenario, state_format="global", **overrides)
    assert play(env, seed=3, policy=policy) > 10


def test_random_maps_beyond_the_presets() -> None:
    for family, seed in [("ellipses", 11), ("dense", 4), ("crossings", 2), ("caves", 7)]:
        env = ca.parallel_env(f"{family}/{seed}", state_format="global", max_cycles=40)
        assert play(env, seed=seed, policy="random") == 40


def test_the_global_state_agrees_with_the_paper_codes_and_the_facts() -> None:
    """The same episode under both formats: obstacles, robots and (where nothing hides it) the
    pheromone level read the same; the rows hold every robot's cell, nest and heading."""
    envs = [ca.parallel_env("paper_dynamic", state_format=f) for f in ("codes", "global")]
    codes_env, env = envs
    obs = [e.reset(seed=2)[0] for e in envs]
    rules = CARulePolicy(env, seed=0)
    codes = paper_cell_codes(env.scenario.n_robots, env.scenario.levels)
    layout = env.simulation.state_layout
    seen_pheromone = 0
    for t in range(40):
        grid, state = codes_env.state(), env.state()
        robot = layout.plane(state, "robot") > 0.5
        np.testing.assert_array_equal(robot, (grid >= 1) & (grid <= env.scenario.n_robots))
        np.testing.assert_array_equal(layout.plane(state, "obstacle") > 0.5, grid == codes["obstacle"])
        marked = (grid >= codes["pheromone_first"]) & (grid < codes["obstacle"])
        level = np.where(marked, grid - codes["pheromone_first"] + 1, 0)
        shown = ~robot & (grid != codes["obstacle"])  # a robot or an obstacle hides the level in the codes
        np.testing.assert_array_equal(layout.plane(state, "pheromone")[shown], level[shown])
        seen_pheromone += int(level.sum())
        facts = env.simulation.facts(0)
        np.testing.assert_array_equal(layout.robots(state, "cell"), facts.robot_rc)
        np.testing.assert_array_equal(layout.robots(state, "nest"), facts.nest_rc)
        np.testing.assert_array_equal(layout.robots(state, "heading"), MOVES[env.world.heading[0]])
        assert state[0] == t
        actions = rules.act(obs[1])
        obs = [e.step(actions)[0] for e in envs]
    assert seen_pheromone > 0


def test_the_state_space_and_the_codes_stay_the_default() -> None:
    codes = ca.parallel_env("paper_rect")
    assert codes.config.state_format == "codes"
    codes.reset(seed=0)
    assert codes.state().dtype == np.int16 and codes.state().shape == (codes.scenario.height, codes.scenario.width)
    env = ca.parallel_env("paper_rect", state_format="global")
    layout = env.simulation.state_layout
    s = env.scenario
    assert layout.size == 1 + len(STATE_PLANES) * s.height * s.width + s.n_robots * 13
    assert env.state_space.shape == (layout.size,) and env.state_space.dtype == np.float32
    with pytest.raises(RuntimeError, match="reset"):
        env.state()


def test_the_aec_form_and_the_physics_backend_give_the_same_kind_of_state() -> None:
    aec = ca.env("paper_rect", state_format="global")
    aec.reset(seed=1)
    assert aec.state_space.contains(aec.state())
    physics = ca.parallel_env("webots_rect", backend="physics", state_format="global")
    physics.reset(seed=0)
    for _ in range(5):
        physics.step({a: 5 for a in physics.agents})
    state = physics.state()
    assert physics.state_space.contains(state) and state[0] == 5


def test_the_same_seed_gives_the_same_states() -> None:
    def states(seed: int) -> list[np.ndarray]:
        env = ca.parallel_env("moving/2", state_format="global", max_cycles=30)
        obs, _ = env.reset(seed=seed)
        rules = CARulePolicy(env, seed=seed)
        out = [env.state()]
        while env.agents:
            obs, *_ = env.step(rules.act(obs))
            out.append(env.state())
        return out

    a, b = states(5), states(5)
    assert len(a) == len(b) and all(np.array_equal(x, y) for x, y in zip(a, b))


def test_a_wrong_state_format_names_the_field_and_the_choices() -> None:
    with pytest.raises(ValueError, match=r"state_format.*'codes'.*'global'"):
        ca.parallel_env("paper_rect", state_format="grid")


def test_the_layout_names_an_unknown_field() -> None:
    layout = StateLayout(4, 5, 3, 2, 4)
    state = np.zeros(layout.size, dtype=np.float32)
    with pytest.raises(ValueError, match="unknown state plane 'walls'.*obstacle"):
        layout.plane(state, "walls")
    with pytest.raises(ValueError, match="unknown state robot field 'goal'.*nest"):
        layout.robots(state, "goal")
