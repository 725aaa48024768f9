"""Start cells per subgroup: groups that enter from different sides, their ASCII syntax, their
formation axes, the bounds over their own starts, and the env, the kernels and the planner on them."""

from __future__ import annotations

import numpy as np
import pytest

import cellular_ants_env as ca
from cellular_ants_env.core.geometry import Rect
from cellular_ants_env.core.scenario import Scenario
from cellular_ants_env.planners import PlannerPolicy
from cellular_ants_env.rollout import rollout
from tests.conftest import act

#: Group 0 (a, a column) enters from the west bound east, group 1 (b, a row) from the north
#: bound south; their paths cross in the middle.
CROSSING = """
...bbb...
.........
.........
a.......A
a.......A
a.......A
.........
.........
...BBB...
"""


def crossing(**params: object) -> Scenario:
    return Scenario.from_ascii(CROSSING, release_interval=2, max_steps=60, name="crossing", **params)  # type: ignore[arg-type]


def test_lettered_map_gives_each_group_its_starts_and_nests_slot_by_slot() -> None:
    s = crossing()
    assert s.n_groups == 2 and s.group_size == 3
    assert s.starts == ((3, 0), (4, 0), (5, 0))  # by column, then row
    assert s.group_starts == (((3, 0), (4, 0), (5, 0)), ((0, 3), (0, 4), (0, 5)))
    assert s.nests == (((3, 8), (4, 8), (5, 8)), ((8, 3), (8, 4), (8, 5)))
    assert s.robot_starts.tolist() == [[3, 0], [4, 0], [5, 0], [0, 3], [0, 4], [0, 5]]
    assert s.formation_axes.tolist() == [[1, 0], [0, 1]]  # a column numbered southward, a row eastward
    assert s.start_cells == s.group_starts
    # open map, Chebyshev steps: slot j of group 0 to nest k is 8 columns away whatever the rows
    assert s.start_nest_steps[0].tolist() == [[8, 8, 8], [8, 8, 8], [8, 8, 8]]
    assert s.group_makespan_bounds == (8, 2 + 8)
    assert s.to_ascii() == CROSSING.strip()  # the lettered form reads back to the same cells
    assert Scenario.from_ascii(s.to_ascii(), release_interval=2, max_steps=60, name="crossing") == s


def test_shared_starts_with_lettered_nests_and_lettered_starts_with_nests_behind() -> None:
    shared = Scenario.from_ascii("S.S\n...\nB.B\nA.A")
    assert shared.group_starts == () and shared.nests == (((3, 0), (3, 2)), ((2, 0), (2, 2)))
    behind = Scenario.from_ascii("a.a\nb.b\n...\n...\nN.N")  # group 1's nests one row behind the N cells
    assert behind.group_starts == (((0, 0), (0, 2)), ((1, 0), (1, 2)))
    assert behind.nests == (((4, 0), (4, 2)), ((3, 0), (3, 2)))
    one = Scenario.from_ascii("a..\n...\n..A")
    assert one.n_groups == 1 and one.group_starts == () and one.starts == ((0, 0),)


@pytest.mark.parametrize(
    ("text", "kwargs", "message"),
    [
        ("S.a\n...\nN.A", {}, "both with 'S' and with group letters"),
        ("a.c\n...\nA.C", {}, "skip group 1 \\('b'\\)"),
        ("a.b\n...\nA.N", {}, "both with 'N'"),
        ("aab\n...\nAAB", {}, "group 1 has 1 start cell"),
        ("a.b\n...\nABB", {}, "group 1 has 2 nest cell"),
        ("a.b\n...\nA.B", {"n_groups": 3}, "n_groups=3, but the map's letters name 2 groups"),
        ("a.b.c\n.....\nA.B..", {}, "start letters name 3 groups, its nest letters 2"),
    ],
)
def test_bad_lettered_maps_are_refused_naming_the_problem(text: str, kwargs: dict[str, int], message: str) -> None:
    with pytest.raises(ValueError, match=message):
        Scenario.from_ascii(text, **kwargs)


def base(**kwargs: object) -> Scenario:
    fields: dict[str, object] = {
        "name": "t",
        "height": 5,
        "width": 5,
        "starts": ((0, 0), (0, 2)),
        "nests": (((4, 0), (4, 2)), ((4, 3), (4, 4))),
        "group_starts": (((0, 0), (0, 2)), ((2, 0), (3, 0))),
    }
    fields.update(kwargs)
    return Scenario(**fields)  # type: ignore[arg-type]


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"group_starts": (((0, 0), (0, 2)),)}, r"group_starts must hold the start cells of every group \(2"),
        ({"group_starts": (((0, 0), (0, 2)), ((2, 0),))}, r"group_starts\[1\] must hold one start per formation slot"),
        ({"group_starts": (((0, 1), (0, 2)), ((2, 0), (3, 0)))}, r"group_starts\[0\]=.* must be Scenario.starts"),
        ({"group_starts": (((0, 0), (0, 2)), ((2, 0), (2, 0)))}, "the start cells of a group must all differ"),
        ({"group_starts": (((0, 0), (0, 2)), ((2, 0), (4, 2)))}, r"nests\[0\]\[1\]=\(4, 2\) is the same cell as"),
        ({"group_starts": (((0, 0), (0, 2)), ((2, 0), (9, 0)))}, r"group_starts\[1\]\[1\]=\(9, 0\) lies off"),
        ({"obstacles": (Rect(1, 0, 1, 5),)}, r"from Scenario.group_starts\[0\]\[0\]=\(0, 0\) around"),
    ],
)
def test_bad_group_starts_are_refused_naming_the_field(kwargs: dict[str, object], message: str) -> None:
    with pytest.raises(ValueError, match=message):
        base(**kwargs)


def test_groups_may_share_start_cells_and_the_bound_uses_each_groups_own() -> None:
    s = base(group_starts=(((0, 0), (0, 2)), ((0, 2), (2, 0))), release_interval=3)
    assert s.robot_starts.tolist() == [[0, 0], [0, 2], [0, 2], [2, 0]]
    # group 1: slot 0 from (0, 2) to (4, 3) or (4, 4): 4; slot 1 from (2, 0) to them: 3 or 4
    assert s.start_nest_steps[1].tolist() == [[4, 4], [3, 4]]
    assert s.group_makespan_bounds == (4, 3 + 4)
    # (0, 2) -> (2, 0): |d_col| = |d_row|, along the columns, westward (once (0, 0): no swaps at all)
    assert s.formation_axes.tolist() == [[0, 1], [0, -1]]


def test_each_group_is_released_on_its_own_starts_and_swaps_along_its_own_axis() -> None:
    env = ca.parallel_env(crossing())
    _, infos = env.reset(seed=0)
    assert infos["robot_3"]["waiting"]
    act(env)
    obs, *_ = act(env)  # step 2: group 1 enters on (0, 3..5) though group 0 never left its starts
    at = {a: tuple(env.world.robot_rc[0, i].tolist()) for i, a in enumerate(env.possible_agents)}
    assert [at[f"robot_{i}"] for i in range(6)] == [(3, 0), (4, 0), (5, 0), (0, 3), (0, 4), (0, 5)]
    assert env.layout.get(obs["robot_3"], "to_start").tolist() == [0, 0]
    # group 1 is a row numbered eastward: robot_3 stepping south past robot_4's row is no crossing
    _, _, _, _, infos = act(env, robot_3="S")
    assert infos["robot_3"]["slot"] == 0 and env.episode_metrics()["swaps"] == 0
    act(env, robot_3="E")  # (1, 4): level with robot_4's column
    _, _, _, _, infos = act(env, robot_3="E")  # (1, 5): strictly beyond robot_4 eastward
    assert (infos["robot_3"]["slot"], infos["robot_4"]["slot"]) == (1, 0)
    assert infos["robot_3"]["nest"].tolist() == [8, 4] and env.episode_metrics()["swaps"] == 1
    # group 0 is a column numbered southward: robot_0 stepping east is no crossing, south past robot_1 is
    act(env, robot_0="E")
    assert env.episode_metrics()["swaps"] == 1
    act(env, robot_0="SE")  # (4, 2): level with robot_1's row
    _, _, _, _, infos = act(env, robot_0="S")  # (5, 2): beyond robot_1 southward
    assert (infos["robot_0"]["slot"], infos["robot_1"]["slot"]) == (1, 0)
    assert infos["robot_0"]["nest"].tolist() == [4, 8] and env.episode_metrics()["swaps"] == 2


def test_compiled_and_numpy_kernels_agree_on_a_crossing() -> None:
    pytest.importorskip("numba")
    runs = []
    for kernels in ("numba", "numpy"):
        env = ca.parallel_env(crossing(), kernels=kernels)
        env.reset(seed=3)
        rng = np.random.default_rng(7)
        trace = []
        while env.agents:
            obs, rewards, *_ = env.step({a: int(rng.integers(0, 9)) for a in env.agents})
            seen = sorted((a, o.tobytes()) for a, o in obs.items())
            trace.append((env.world.robot_rc.copy(), sorted(rewards.items()), seen))
        runs.append((trace, env.episode_metrics()))
    (a, ma), (b, mb) = runs
    assert len(a) == len(b) and ma == mb
    for x, y in zip(a, b, strict=True):
        assert np.array_equal(x[0], y[0]) and x[1] == y[1] and x[2] == y[2]


def test_the_planner_brings_both_groups_home_across_each_other_not_below_the_bound() -> None:
    env = ca.parallel_env(crossing())
    metrics = rollout(env, PlannerPolicy(env), 0).metrics
    assert metrics["success"] and metrics["collisions"] == 0
    assert metrics["makespan"] >= env.scenario.makespan_bound == 10
