"""Property tests over random scenarios and random actions."""

from __future__ import annotations

import numpy as np
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import cellular_ants_env as ca
from cellular_ants_env.core.world import MOVER, WALL
from cellular_ants_env.types import WAITING


@st.composite
def scenarios(draw: st.DrawFn) -> ca.Scenario:
    height, width = draw(st.integers(4, 9)), draw(st.integers(3, 9))
    group = draw(st.integers(1, min(3, width)))
    cols = sorted(draw(st.lists(st.integers(0, width - 1), min_size=group, max_size=group, unique=True)))
    shapes = []
    for _ in range(draw(st.integers(0, 3))):
        r, c = draw(st.integers(1, height - 3)), draw(st.integers(0, width - 1))
        shapes.append(ca.Rect(r, c, draw(st.integers(1, 2)), draw(st.integers(1, 3))))
    movers = []
    if draw(st.booleans()) and height >= 6:
        r = draw(st.integers(2, height - 4))
        movers.append(ca.MovingObstacle(ca.Rect(r, 0, 1, 1), ((0, width - 1),), period=draw(st.integers(1, 3))))
    try:
        return ca.Scenario(
            name="prop",
            height=height,
            width=width,
            starts=tuple((0, c) for c in cols),
            nests=(tuple((height - 1, c) for c in cols), tuple((height - 2, c) for c in cols)),
            obstacles=tuple(shapes),
            moving_obstacles=tuple(movers),
            release_interval=draw(st.integers(0, 5)),
            levels=draw(st.integers(1, 4)),
            evaporation_period=draw(st.integers(1, 3)),
            max_steps=30,
        )
    except ValueError:
        return ca.get_scenario("paper_dynamic")  # an unsolvable draw: fall back to a valid map


@settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(scenarios(), st.integers(0, 2**31 - 1))
def test_invariants_hold_under_random_actions(scenario: ca.Scenario, seed: int) -> None:
    env = ca.parallel_env(scenario)
    obs, _ = env.reset(seed=seed)
    rng = np.random.default_rng(seed)
    world = env.world
    levels = scenario.levels
    while True:
        on_grid = world.status[0] != WAITING
        cells = world.robot_rc[0, on_grid]
        assert len({tuple(c) for c in cells.tolist()}) == len(cells)  # no two robots share a cell
        assert (cells >= 0).all() and (cells[:, 0] < scenario.height).all() and (cells[:, 1] < scenario.width).all()
        blocked = world.cells(WALL | MOVER)[0]
        assert not blocked[cells[:, 0], cells[:, 1]].any()  # never on an obstacle
        pher = world.pheromone()
        assert pher.min() >= 0 and pher.max() <= levels
        for agent, o in obs.items():
            assert o.dtype == np.float32 and env.observation_space(agent).contains(o)
        if not env.agents:
            break
        obs, *_ = env.step({a: int(rng.integers(0, 9)) for a in env.agents})
