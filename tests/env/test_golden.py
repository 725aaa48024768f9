"""Golden values: every reward term and every episode metric on small maps, computed by hand.

Reward weights are binary fractions so every expected value is exact:
progress 1, collision 1/2, formation 1/4, arrival 4, step 1/8. A robot's reward is
``progress x (distance to its nest gained) - collision x (its move failed) - formation x (mean
deviation of the formation pairs it belongs to) + arrival x (it arrived) - step`` (the last two
terms only while it is on the grid and not yet arrived before the step).
"""

from __future__ import annotations

import math

import pytest

import cellular_ants_env as ca
from tests.conftest import act, ascii_env

WEIGHTS = {"progress": 1.0, "collision": 0.5, "formation": 0.25, "arrival": 4.0, "step": 0.125}

# Two robots in one subgroup: robot_0 from (0, 0) to its nest (4, 0), robot_1 from (0, 2) to (4, 2).
TWO_LANES = """
S.S
...
.#.
...
N.N
"""


def test_every_reward_term_and_metric_of_a_two_robot_episode() -> None:
    env = ascii_env(TWO_LANES, rewards=WEIGHTS)
    env.reset(seed=0)
    assert env.scenario.makespan_lower_bound == 4  # 4 geodesic steps each, both released at step 0
    steps = [
        # (moves, expected rewards). Remaining distances after the step, r0 / r1, and the pair's deviation:
        # 1: r0 S to (1,0): gains 1; 3 / 4, deviation 1 -> r0 1 - 1/4 - 1/8, r1 0 - 1/4 - 1/8
        ({"robot_0": "S"}, {"robot_0": 0.625, "robot_1": -0.375}),
        # 2: r0 S to (2,0); r1 E into the grid's edge: a failed move; 2 / 4, deviation 2
        ({"robot_0": "S", "robot_1": "E"}, {"robot_0": 0.375, "robot_1": -1.125}),
        # 3: r0 SE to (3,1), one geodesic step from its nest; r1 S to (1,2); 1 / 3, deviation 2
        ({"robot_0": "SE", "robot_1": "S"}, {"robot_0": 0.375, "robot_1": 0.375}),
        # 4: r0 SW onto its nest: progress 1 + arrival 4; r1 S to (2,2); 0 / 2, deviation 2
        ({"robot_0": "SW", "robot_1": "S"}, {"robot_0": 4.375, "robot_1": 0.375}),
        # 5: r0 has arrived (an absorbing agent: reward 0); r1 S to (3,2); 0 / 1: the pair still counts
        ({"robot_1": "S"}, {"robot_0": 0.0, "robot_1": 0.625}),
        # 6: r1 onto its nest; deviation 0
        ({"robot_1": "S"}, {"robot_0": 0.0, "robot_1": 4.875}),
    ]
    for k, (moves, expected) in enumerate(steps, start=1):
        _, rewards, terminations, truncations, _ = act(env, **moves)
        assert rewards == expected, f"step {k}"
        assert not any(truncations.values())
    assert terminations == {"robot_0": True, "robot_1": True} and not env.agents
    metrics = env.episode_metrics()
    travelled = (2 + 2 * math.sqrt(2)) + 4  # r0: S, S, SE, SW; r1: S x 4 (the failed move is no path)
    assert metrics == {
        "success_rate": 1.0,
        "success": True,
        "makespan": 6,  # the last arrival
        "makespan_lower_bound": 4,
        "collisions": 1,
        "path_length": pytest.approx(travelled, abs=1e-12),
        "path_efficiency": pytest.approx((4 + 4) / travelled, abs=1e-12),  # straight lines over paths
        "formation_error": pytest.approx((1 + 2 + 2 + 2 + 1 + 0) / 6, abs=1e-12),  # one pair, six steps
        "swaps": 0,
        "steps": 6,
    }


def test_a_truncated_episode_counts_what_arrived() -> None:
    env = ascii_env(TWO_LANES, rewards=WEIGHTS, max_steps=5)
    env.reset(seed=0)
    for _ in range(4):
        act(env, robot_0="S")  # r0 home at step 4, r1 never moves
    _, rewards, _, truncations, _ = act(env)
    # r1 stays 4 from its nest and r0 is home (0): the pair still counts, deviation 4
    assert truncations == {"robot_0": True, "robot_1": True} and rewards == {"robot_0": 0.0, "robot_1": -1.125}
    metrics = env.episode_metrics()
    assert metrics["success_rate"] == 0.5 and metrics["success"] is False
    assert metrics["makespan"] == 5  # the steps run, when not every robot arrived
    assert metrics["path_length"] == 4.0 and metrics["path_efficiency"] == 1.0  # over the robots that arrived
    # deviations 1, 2, 3, 4 while r0 walks, then 4 at step 5 (r0 arrived, r1 not: the pair counts)
    assert metrics["formation_error"] == pytest.approx((1 + 2 + 3 + 4 + 4) / 5)
    assert metrics["collisions"] == 0 and metrics["steps"] == 5


# One robot from (0, 0) to (3, 0) behind a wall: 4 geodesic steps, 3 Chebyshev steps.
WALLED = """
S..
##.
...
N..
"""


@pytest.mark.parametrize(
    ("progress", "gains"),
    [
        ("geodesic", [1.0, 1.0, 1.0, 1.0]),  # E, SE, SW, SW: every step one step nearer around the wall
        ("chebyshev", [0.0, 1.0, 1.0, 1.0]),  # the first step E is no nearer as the crow flies
        ("auto", [1.0, 1.0, 1.0, 1.0]),  # geodesic on a small map
    ],
)
def test_progress_is_geodesic_or_chebyshev_as_asked(progress: str, gains: list[float]) -> None:
    env = ascii_env(WALLED, rewards={**WEIGHTS, "step": 0.0, "arrival": 0.0}, progress=progress)
    env.reset(seed=0)
    got = [act(env, robot_0=move)[1]["robot_0"] for move in ("E", "SE", "SW", "SW")]
    assert got == gains and not env.agents


# Two robots that cross: robot_0 from (0, 0) to (3, 0), robot_1 from (0, 3) to (3, 3).
CROSSING = """
S..S
....
....
N..N
"""


def test_a_slot_swap_is_no_progress_and_progress_then_counts_to_the_new_nest() -> None:
    env = ascii_env(CROSSING, rewards={**WEIGHTS, "formation": 0.0, "step": 0.0})
    env.reset(seed=0)
    act(env, robot_0="E", robot_1="S")
    act(env, robot_0="E", robot_1="S")
    act(env, robot_1="W")  # r0 at (0, 2), r1 at (2, 2)
    # r0 SE to (1, 3), strictly east of r1: they swap slots and nests. Measured to the new nests
    # r0 would gain 1 (3 -> 2) and r1 lose 1 (1 -> 2): a new nest is not progress, both get 0
    _, rewards, _, _, infos = act(env, robot_0="SE")
    assert rewards == {"robot_0": 0.0, "robot_1": 0.0}
    assert (infos["robot_0"]["slot"], infos["robot_0"]["nest"].tolist()) == (1, [3, 3])
    assert (infos["robot_1"]["slot"], infos["robot_1"]["nest"].tolist()) == (0, [3, 0])
    # from now on progress is measured to the new nests
    _, rewards, _, _, _ = act(env, robot_0="S", robot_1="SW")
    assert rewards == {"robot_0": 1.0, "robot_1": 1.0}
    assert env.episode_metrics()["swaps"] == 1


def test_formation_penalty_is_the_mean_over_the_pairs_a_robot_belongs_to() -> None:
    # three robots in a row: the middle one belongs to two pairs
    env = ascii_env("S.S.S\n.....\n.....\n.....\nN.N.N", rewards={**WEIGHTS, "progress": 0.0, "step": 0.0})
    env.reset(seed=0)
    # robot_0 stays (4 to go), robot_1 S (3 to go), robot_2 S twice (2 to go after step 2)
    act(env, robot_1="S", robot_2="S")  # remaining 4, 3, 3: pair deviations 1 and 0
    _, rewards, _, _, _ = act(env, robot_2="S")  # remaining 4, 3, 2: pair deviations 1 and 1
    assert rewards == {"robot_0": -0.25, "robot_1": -0.25, "robot_2": -0.25}
    _, rewards, _, _, _ = act(env, robot_0="S", robot_2="N")  # 3, 3, 3: deviations 0 and 0
    assert rewards == {"robot_0": 0.0, "robot_1": 0.0, "robot_2": 0.0}
    _, rewards, _, _, _ = act(env, robot_0="S")  # 2, 3, 3: deviations 1 and 0
    assert rewards == {"robot_0": -0.25, "robot_1": -0.125, "robot_2": 0.0}
    assert env.episode_metrics()["formation_error"] == pytest.approx((0.5 + 1 + 0 + 0.5) / 4)


def test_waiting_robots_get_nothing_and_count_in_no_pair() -> None:
    # two subgroups of one robot each would have no pairs: use two groups of two
    text = "S.S\n...\n...\nN.N"
    env = ascii_env(text, n_groups=2, rewards=WEIGHTS, release_interval=3)
    env.reset(seed=0)
    _, rewards, _, _, _ = act(env, robot_0="S", robot_1="S")  # group 1 (robots 2, 3) waits
    assert rewards["robot_2"] == rewards["robot_3"] == 0.0
    assert rewards["robot_0"] == rewards["robot_1"] == 1.0 - 0.125  # level: no deviation


def test_physics_metrics_on_bodies_are_the_contacts_and_the_bodies_paths() -> None:
    env = ca.parallel_env("paper_rect", backend="physics")
    env.reset(seed=0)
    act(env, **dict.fromkeys([f"robot_{i}" for i in range(5)], "N"))  # group 0 into the frame
    metrics = env.episode_metrics()
    assert metrics["obstacle_contacts"] == 5 and metrics["robot_contacts"] == 0 and metrics["collisions"] == 5
    assert metrics["path_length_mm"] == pytest.approx(metrics["path_length"] * metrics["cell_mm"])
    assert metrics["sim_seconds"] == 1.5 and metrics["cell_mm"] == 78.0  # 78 mm cells take 1.5 s a step
    assert metrics["steps"] == 1 and metrics["success_rate"] == 0.0


def test_the_subgroups_formation_deviation_after_each_step() -> None:
    env = ascii_env(TWO_LANES, rewards=WEIGHTS)
    env.reset(seed=0)
    assert env.formation_deviation() == [0.0]
    seen = []
    for moves in ({"robot_0": "S"}, {"robot_0": "S", "robot_1": "E"}, {"robot_0": "SE", "robot_1": "S"}):
        act(env, **moves)
        seen.append(env.formation_deviation())
    assert seen == [[1.0], [2.0], [2.0]]
    assert env.arrival_steps() == [-1, -1]
    assert env.simulation.done().tolist() == [False]
    act(env, robot_0="SW", robot_1="S")
    assert env.arrival_steps() == [4, -1] and env.formation_deviation() == [2.0]


def test_a_subgroup_not_yet_released_has_no_deviation_and_no_pair_counts() -> None:
    # two subgroups of two on a 4-row map, the second released at step 10
    env = ascii_env("S.S\n...\n...\nN.N", n_groups=2, rewards=WEIGHTS, release_interval=10)
    env.reset(seed=0)
    assert env.formation_deviation() == [0.0, -1.0]
    for _ in range(3):
        act(env, robot_0="S", robot_1="S")  # group 0 home together at step 3
    assert env.formation_deviation() == [0.0, -1.0]
    for _ in range(6):
        act(env)  # steps 4..9: no pair counts (group 0 both home, group 1 waiting)
    act(env)  # step 10: group 1 is released (its pair counts from the next step)
    act(env, robot_2="S")  # step 11: group 1's pair deviates by 1
    metrics = env.episode_metrics()
    assert env.formation_deviation() == [0.0, 1.0]
    # steps with a counted pair: 1, 2, 3 (deviation 0) and 11 (deviation 1)
    assert metrics["formation_error"] == pytest.approx(1 / 4)


def test_after_a_swap_the_formation_pairs_follow_the_new_slots() -> None:
    env = ascii_env(CROSSING, rewards={**WEIGHTS, "progress": 0.0, "step": 0.0})
    env.reset(seed=0)
    act(env, robot_0="E", robot_1="S")
    act(env, robot_0="E", robot_1="S")
    act(env, robot_1="W")
    act(env, robot_0="SE")  # the swap: robot_1 is slot 0 now, robot_0 slot 1 (robot_1's right neighbour)
    # robot_1 SW to (3, 1): 1 from its new nest (3, 0); robot_0 stays at (1, 3): 2 from (3, 3)
    _, rewards, _, _, _ = act(env, robot_1="SW")
    assert rewards == {"robot_0": -0.25, "robot_1": -0.25}  # one pair (robot_1, robot_0), deviation 1
    assert env.formation_deviation() == [1.0]


def test_metrics_of_an_episode_where_nobody_moves_or_pairs() -> None:
    env = ascii_env("S\n.\nN", max_steps=3)  # one robot: no formation pair
    env.reset(seed=0)
    while env.agents:
        act(env)
    metrics = env.episode_metrics()
    assert metrics["path_efficiency"] == 0.0 and metrics["formation_error"] == 0.0 and metrics["path_length"] == 0.0
    assert metrics["success_rate"] == 0.0 and metrics["makespan"] == 3 and env.simulation.done().tolist() == [True]


def test_a_column_formation_swaps_along_its_own_axis() -> None:
    # robot_0 from (0, 0) to (0, 3), robot_1 from (3, 0) to (3, 3): slots run down the column
    env = ascii_env("S..N\n....\n....\nS..N")
    env.reset(seed=0)
    act(env, robot_0="S", robot_1="NE")  # (1, 0) and (2, 1)
    _, _, _, _, infos = act(env, robot_0="S")  # (2, 0): level with robot_1 along the column, no swap
    assert infos["robot_0"]["slot"] == 0
    _, _, _, _, infos = act(env, robot_0="S")  # (3, 0): strictly below robot_1: they swap
    assert (infos["robot_0"]["slot"], infos["robot_0"]["nest"].tolist()) == (1, [3, 3])
    assert env.episode_metrics()["swaps"] == 1
