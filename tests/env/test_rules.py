"""Rules of movement, conflicts, pheromone, arrival, release and moving obstacles on ASCII maps."""

from __future__ import annotations

import numpy as np

from cellular_ants_env import MovingObstacle, Rect
from cellular_ants_env.core.observe import observe_reference
from tests.conftest import act, ascii_env, cell


def test_move_into_obstacle_or_edge_does_not_happen_and_counts_a_collision() -> None:
    env = ascii_env("S#.\n...\n..N")
    env.reset(seed=0)
    _, _, _, _, infos = act(env, robot_0="E")
    assert cell(env, "robot_0") == (0, 0) and infos["robot_0"]["collided"]
    _, _, _, _, infos = act(env, robot_0="N")  # the grid's edge
    assert cell(env, "robot_0") == (0, 0) and infos["robot_0"]["collided"]
    _, _, _, _, infos = act(env, robot_0="S")
    assert cell(env, "robot_0") == (1, 0) and not infos["robot_0"]["collided"]
    assert env.episode_metrics()["collisions"] == 2


def test_a_cell_occupied_at_the_start_of_the_step_is_closed_even_if_its_robot_leaves() -> None:
    env = ascii_env("SS.\n...\nNN.")
    env.reset(seed=0)
    _, _, _, _, infos = act(env, robot_0="E", robot_1="E")
    assert cell(env, "robot_0") == (0, 0) and infos["robot_0"]["collided"]
    assert cell(env, "robot_1") == (0, 2) and not infos["robot_1"]["collided"]


def test_two_robots_claiming_one_cell_lower_index_wins() -> None:
    env = ascii_env("S.S\n...\nN.N")
    env.reset(seed=0)
    _, _, _, _, infos = act(env, robot_0="E", robot_1="W")
    assert cell(env, "robot_0") == (0, 1) and not infos["robot_0"]["collided"]
    assert cell(env, "robot_1") == (0, 2) and infos["robot_1"]["collided"]


def test_robots_cannot_swap_cells() -> None:
    env = ascii_env("SS\n..\nNN")
    env.reset(seed=0)
    _, _, _, _, infos = act(env, robot_0="E", robot_1="W")
    assert (cell(env, "robot_0"), cell(env, "robot_1")) == ((0, 0), (0, 1))
    assert infos["robot_0"]["collided"] and infos["robot_1"]["collided"]


def test_a_robot_leaving_a_cell_marks_it_with_the_top_level_which_evaporates() -> None:
    env = ascii_env("S..\n...\n...\n..N", levels=3, evaporation_period=2, max_steps=50)
    env.reset(seed=0)
    act(env, robot_0="S")
    levels = []
    for _ in range(8):
        levels.append(int(env.world.pheromone()[0, 0, 0]))
        act(env)
    assert levels == [3, 3, 2, 2, 1, 1, 0, 0]
    codes = env.state()
    assert codes[0, 0] == 0  # free again in the paper's codes


def test_arrival_with_leave_terminates_and_the_robot_stays_as_an_occupied_cell() -> None:
    env = ascii_env("S.\nNS\n.N", on_arrival="leave")
    env.reset(seed=0)
    _, rewards, terms, _, infos = act(env, robot_0="S")
    assert terms == {"robot_0": True, "robot_1": False}
    assert infos["robot_0"]["arrived"] and rewards["robot_0"] > 1.0
    assert env.agents == ["robot_1"]
    _, _, _, _, infos = act(env, robot_1="W")  # into the arrived robot
    assert infos["robot_1"]["collided"] and cell(env, "robot_0") == (1, 0)
    _, _, terms, truncs, infos = act(env, robot_1="S")
    assert terms == {"robot_1": True} and not truncs["robot_1"] and env.agents == []
    assert env.episode_metrics()["success"] and env.episode_metrics()["makespan"] == 3


def test_arrival_with_stay_keeps_the_robot_as_an_absorbing_agent_to_the_end() -> None:
    env = ascii_env("S.\nNS\n.N")  # on_arrival="stay", the default
    env.reset(seed=0)
    obs, rewards, terms, truncs, infos = act(env, robot_0="S")
    assert terms == truncs == {"robot_0": False, "robot_1": False} and rewards["robot_0"] > 1.0
    assert env.agents == ["robot_0", "robot_1"] and infos["robot_0"]["arrived"]
    assert env.layout.get(obs["robot_0"], "arrived")[0] == 1
    _, rewards, _, _, infos = act(env, robot_0="E", robot_1="W")  # robot_0's move is ignored
    assert rewards["robot_0"] == 0.0 and not infos["robot_0"]["collided"] and cell(env, "robot_0") == (1, 0)
    assert infos["robot_1"]["collided"]
    _, rewards, terms, truncs, _ = act(env, robot_1="S")
    assert terms == {"robot_0": True, "robot_1": True} and not any(truncs.values()) and env.agents == []
    assert rewards["robot_0"] == 0.0 and env.episode_metrics()["makespan"] == 3


def test_later_group_waits_off_grid_then_is_released_and_its_action_is_ignored_before() -> None:
    from cellular_ants_env import Scenario, parallel_env

    scenario = Scenario.from_ascii("S\n.\n.\n.\nN", n_groups=2, release_interval=3)
    env = parallel_env(scenario)
    obs, infos = env.reset(seed=0)
    assert infos["robot_1"]["cell"].tolist() == [-1, -1] and infos["robot_1"]["waiting"]
    assert env.layout.get(obs["robot_1"], "waiting")[0] == 1
    assert not env.layout.get(obs["robot_1"], "robot").any()  # a waiting robot sees nothing
    act(env, robot_0="S", robot_1="S")
    act(env, robot_0="S", robot_1="S")
    _, _, _, _, infos = act(env, robot_0="S", robot_1="S")
    assert infos["robot_1"]["cell"].tolist() == [0, 0]  # released at step 3, the S moves before were ignored
    assert env.layout.get(env.step({"robot_0": 0, "robot_1": 5})[0]["robot_1"], "waiting")[0] == 0


def test_release_waits_while_the_start_cell_is_occupied() -> None:
    from cellular_ants_env import Scenario, parallel_env

    env = parallel_env(Scenario.from_ascii("S\n.\n.\nN", n_groups=2, release_interval=1))
    env.reset(seed=0)
    _, _, _, _, infos = act(env)  # robot_0 stays on the shared start
    assert infos["robot_1"]["waiting"]
    _, _, _, _, infos = act(env, robot_0="S")
    assert infos["robot_1"]["cell"].tolist() == [0, 0] and not infos["robot_1"]["waiting"]


def test_moving_obstacle_waits_instead_of_moving_onto_a_robot() -> None:
    mover = MovingObstacle(Rect(1, 0, 1, 1), waypoints=((0, 2),), period=1)
    env = ascii_env(".S.\n...\n.N.", moving_obstacles=(mover,))
    env.reset(seed=0)
    act(env, robot_0="S")  # robot to (1, 1); the obstacle at (1, 0) wants (1, 1): it waits
    assert env.world.cells(2)[0, 1].tolist() == [True, False, False]
    act(env, robot_0="SE")  # the robot leaves (1, 1): the obstacle follows into it in the same step
    assert env.world.cells(2)[0, 1].tolist() == [False, True, False]


def test_moving_obstacle_blocks_robots_and_follows_its_track() -> None:
    mover = MovingObstacle(Rect(1, 0, 1, 1), waypoints=((0, 2),), period=2, mode="bounce")
    env = ascii_env("..S\n...\n..N", moving_obstacles=(mover,), max_steps=50)
    env.reset(seed=0)
    columns = []
    for _ in range(8):
        columns.append(int(np.flatnonzero(env.world.cells(2)[0, 1])[0]))
        act(env)
    assert columns == [0, 0, 1, 1, 2, 2, 1, 1]


def test_vectorised_observations_agree_with_the_loop_reference(rng: np.random.Generator) -> None:
    from cellular_ants_env import parallel_env

    for scenario in ("paper_rect", "paper_dynamic", "moving/3"):
        for radio in (None, 3):
            env = parallel_env(scenario, radio_range=radio)
            obs, _ = env.reset(seed=0)
            for _ in range(60):
                expected = observe_reference(env.world, env.layout, radio)[0]
                for agent, o in obs.items():
                    assert np.array_equal(o, expected[env.possible_agents.index(agent)]), (scenario, agent)
                if not env.agents:
                    break
                obs, *_ = env.step({a: int(rng.integers(0, 9)) for a in env.agents})


def test_neighbours_that_cross_swap_slots_and_nests() -> None:
    # Fig. 9.7b: a bypass puts robot_0 (slot 0) beyond robot_1 (slot 1); they exchange slots.
    env = ascii_env("S.S..\n.....\n.....\nN.N..")
    env.reset(seed=0)
    act(env, robot_0="SE")  # robot_0 to (1, 1), still left of robot_1 at (0, 2)
    _, _, _, _, infos = act(env, robot_0="E")  # (1, 2): level with robot_1's column, no crossing
    assert infos["robot_0"]["slot"] == 0 and env.episode_metrics()["swaps"] == 0
    obs, _, _, _, infos = act(env, robot_0="E")  # (1, 3): strictly beyond robot_1
    assert (infos["robot_0"]["slot"], infos["robot_1"]["slot"]) == (1, 0)
    assert infos["robot_0"]["nest"].tolist() == [3, 2] and infos["robot_1"]["nest"].tolist() == [3, 0]
    assert env.layout.get(obs["robot_0"], "to_nest").tolist() == [2, -1]
    assert env.layout.get(obs["robot_0"], "to_start").tolist() == [-1, -1]  # slot 1 starts at (0, 2)
    assert env.layout.get(obs["robot_1"], "right_present")[0] == 1  # robot_1's right is now robot_0
    assert env.layout.get(obs["robot_1"], "right").tolist() == [1, 1]
    assert env.episode_metrics()["swaps"] == 1


def test_slot_swaps_can_be_turned_off() -> None:
    env = ascii_env("S.S..\n.....\n.....\nN.N..", slot_swaps=False)
    env.reset(seed=0)
    for move in ("SE", "E", "E"):
        _, _, _, _, infos = act(env, robot_0=move)
    assert infos["robot_0"]["slot"] == 0 and env.episode_metrics()["swaps"] == 0


def test_no_masked_in_move_of_a_lone_robot_is_ever_refused() -> None:
    from cellular_ants_env import Scenario, parallel_env

    text = """
    S.........
    ..###.....
    ..#...##..
    ......#...
    .##.......
    ....#..##.
    ....#.....
    .........N
    """
    env = parallel_env(Scenario.from_ascii(text, n_groups=1, max_steps=400))
    rng = np.random.default_rng(0)
    moves = refused_masked_out = 0
    for seed in range(3):
        _, infos = env.reset(seed=seed)
        while env.agents:
            mask = infos["robot_0"]["action_mask"]
            allowed = np.flatnonzero(mask)
            action = int(rng.choice(allowed)) if rng.random() < 0.9 else int(rng.integers(0, 9))
            _, _, _, _, infos = env.step({"robot_0": action})
            if mask[action]:
                moves += action != 0
                assert not infos["robot_0"]["collided"], (seed, action)
            else:
                refused_masked_out += int(infos["robot_0"]["collided"])
    assert moves > 300 and refused_masked_out > 0  # the mask is not trivially all ones
