"""The CA-rule policy: each rule family on small maps, legality, batching, the paper as oracle."""

from __future__ import annotations

from typing import Any

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import cellular_ants_env as ca
from cellular_ants_env.layout import ObservationLayout
from cellular_ants_env.policies import CARulePolicy
from cellular_ants_env.policies.rules import ADDITIONS, FAMILY_NAMES, RING, RING_MOORE
from cellular_ants_env.rollout import rollout
from cellular_ants_env.types import ACTION_NAMES, MOORE_OF_ACTION

ACTION = {name: i for i, name in enumerate(ACTION_NAMES)}


def make_obs(layout: ObservationLayout, **fields: Any) -> np.ndarray:
    """One observation with the named fields set (the rest 0); Moore fields by cell names."""
    obs = np.zeros(layout.size, dtype=np.float32)
    for name, value in fields.items():
        sl = layout.slices[name]
        if name in ("obstacle", "robot", "nest", "pheromone"):
            for direction, level in value.items():
                obs[sl.start + MOORE_OF_ACTION[ACTION[direction]]] = level
        else:
            obs[sl] = value
    return obs


def decide(policy: CARulePolicy, obs: np.ndarray) -> tuple[str, str]:
    action = int(policy.act_batch(obs[None], np.array([0]))[0])
    return ACTION_NAMES[action], FAMILY_NAMES[int(policy.family[0])]


@pytest.fixture
def env() -> ca.CellularAntsEnv:
    return ca.parallel_env("paper_rect")


@pytest.mark.parametrize(
    ("slot_offset", "blocked", "move"),
    [
        (1.0, {"S": 1, "SE": 1, "SW": 1}, "E"),  # right of centre bypasses right (east)
        (-1.0, {"S": 1, "SE": 1, "SW": 1}, "W"),  # left of centre bypasses left
        (0.0, {"S": 1, "SE": 1, "SW": 1, "W": 1, "NW": 1}, "E"),  # centre: the side with more free cells
        (0.0, {"S": 1, "SE": 1, "SW": 1, "E": 1, "NE": 1}, "W"),
        (0.0, {"S": 1, "SE": 1, "SW": 1}, "E"),  # centre, a tie: right
        (1.0, {"SW": 1}, "S"),  # an obstacle beside the way: straight on
    ],
)
def test_collision_avoidance_picks_the_side_from_the_slot(
    env: ca.CellularAntsEnv, slot_offset: float, blocked: dict[str, int], move: str
) -> None:
    policy = CARulePolicy(env)
    # the robot waits for a step to see whether the obstacle moves, then bypasses
    obs = make_obs(
        env.layout, obstacle=blocked, to_nest=(10, 0), to_start=(-5, 0), slot_offset=slot_offset, heading=(1, 0)
    )
    first = decide(policy, obs)
    second = decide(policy, obs) if blocked.get("S") else first
    assert first[1] == second[1] == "avoidance"
    assert second[0] == move
    if blocked.get("S"):
        assert first[0] == "stay"


def test_a_moving_obstacle_is_waited_for() -> None:
    env = ca.parallel_env("paper_rect")
    policy = CARulePolicy(env, mover_wait=3)
    before = make_obs(env.layout, obstacle={"S": 1, "SE": 1}, to_nest=(10, 0), to_start=(-5, 0), slot_offset=1.0)
    after = make_obs(env.layout, obstacle={"S": 1, "SW": 1}, to_nest=(10, 0), to_start=(-5, 0), slot_offset=1.0)
    moves = [decide(policy, o)[0] for o in (before, after, before, after, after)]
    assert moves[:3] == ["stay", "stay", "stay"]  # the obstacle keeps changing: wait (up to 3 steps)
    assert moves[3] != "stay"  # waited long enough: bypass


def test_wall_following_returns_to_the_line_and_arrives() -> None:
    text = """
    ..S..
    .....
    .###.
    .###.
    .....
    ..N..
    """
    env = ca.parallel_env(ca.Scenario.from_ascii(text, n_groups=1))
    record = rollout(env, CARulePolicy(env), seed=0)
    assert record.metrics["success"] and record.metrics["collisions"] == 0
    assert record.groups[0].families["avoidance"] > 0


def test_pheromone_choice_follows_eq_9_4_quantised(env: ca.CellularAntsEnv) -> None:
    # Fig. 9.6a: two front cells with pheromone 5 and 1, equally far from the nest: p = 5/6, 1/6,
    # quantised to tenths: 0.8 and 0.2.
    obs = make_obs(env.layout, pheromone={"SW": 5, "SE": 1}, to_nest=(10, 0), to_start=(-3, 0), heading=(1, 0))
    picks = []
    for seed in range(400):
        policy = CARulePolicy(env, seed=seed)
        picks.append(decide(policy, obs))
    assert {family for _, family in picks} == {"pheromone"}
    share = sum(move == "SW" for move, _ in picks) / len(picks)
    assert 0.72 < share < 0.88
    assert {move for move, _ in picks} == {"SW", "SE"}


def test_pheromone_behind_is_not_followed(env: ca.CellularAntsEnv) -> None:
    obs = make_obs(env.layout, pheromone={"N": 10}, to_nest=(10, 0), to_start=(-3, 0), heading=(1, 0))
    move, family = decide(CARulePolicy(env), obs)
    assert (move, family) == ("S", "formation")


@pytest.mark.parametrize(
    ("left", "right", "move"),
    [
        ((0, -5), (0, 5), "S"),  # Fig. 9.7a: neighbours level: move on together
        ((-2, -5), (0, 5), "stay"),  # the left neighbour is behind: wait for it
        ((0, -5), (-1, 1), "S"),  # a neighbour behind but right beside: do not block it
    ],
)
def test_formation_control(env: ca.CellularAntsEnv, left: tuple[int, int], right: tuple[int, int], move: str) -> None:
    obs = make_obs(
        env.layout, to_nest=(10, 0), to_start=(-3, 0), left=left, right=right, left_present=1, right_present=1
    )
    assert decide(CARulePolicy(env), obs) == (move, "formation")


@pytest.mark.parametrize(
    ("hit", "rules", "move"), [(10.0, {}, "SE"), (10.0, {"without": ("leave_nearer",)}, "N"), (8.0, {}, "N")]
)
def test_a_bypass_ends_wherever_the_robot_is_nearer_than_its_hit_point(
    env: ca.CellularAntsEnv, hit: float, rules: dict[str, Any], move: str
) -> None:
    """``leave_nearer``: a robot going round a wall on its east side (counter-clockwise), three
    cells off its line (start (0, 0), nest (13, 0)), 8 cells from the nest: with its greedy move
    (south-east) free it leaves the wall if it hit it 10 cells from the nest; Bug2 alone (or a
    hit point no farther than here) keeps it on the wall, to the free cell north."""
    policy = CARulePolicy(env, **rules)
    east = int(np.flatnonzero((RING == (0, 1)).all(axis=1))[0])
    policy.memory.bypass[0], policy.memory.hit[0], policy.memory.side[0], policy.memory.wall[0] = True, hit, 1, east
    obs = make_obs(env.layout, obstacle={"E": 1, "NE": 1}, to_nest=(8, 3), to_start=(-5, 3), heading=(1, 0))
    assert decide(policy, obs) == (move, "avoidance")


@pytest.mark.parametrize(
    ("to_nest", "to_start", "rules", "move"),
    [
        ((10, 0), (-3, 0), {}, "stay"),  # on its line: wait for the neighbour behind
        ((10, 3), (-3, 3), {}, "SE"),  # three cells off its line: go on
        ((10, 3), (-3, 3), {"without": ("wait_on_line",)}, "stay"),
        ((6, 3), (-7, 3), {}, "stay"),  # off its line but within regroup_distance (6) of the nest
        ((7, 3), (-6, 3), {}, "SE"),
        ((5, 3), (-8, 3), {"regroup_distance": 4}, "SE"),
    ],
)
def test_off_its_line_a_robot_does_not_wait_for_the_formation(
    env: ca.CellularAntsEnv, to_nest: tuple[int, int], to_start: tuple[int, int], rules: dict[str, Any], move: str
) -> None:
    obs = make_obs(
        env.layout, to_nest=to_nest, to_start=to_start, left=(-2, -5), right=(0, 5), left_present=1, right_present=1
    )
    assert decide(CARulePolicy(env, **rules), obs) == (move, "formation")


@pytest.mark.parametrize(
    ("release", "left", "rules", "move"),
    [
        # released with the right neighbour 10 cells east: nests lie 10 cells apart too
        ((0, 0), (0, -5), {}, "stay"),  # beside, but 5 steps from its nest (this robot: 3): wait
        ((0, 0), (0, -5), {"without": ("level_arrival",)}, "S"),  # level in the line: go on
        ((0, 0), (0, -8), {}, "S"),  # 3 steps from its nest, as this robot: go on together
        ((0, 0), (-1, -13), {}, "stay"),  # behind, 4 steps from its nest
        ((1, 0), (0, -5), {}, "S"),  # heard only after its first move: no spacing known, the line counts
    ],
)
def test_on_the_final_approach_a_robot_waits_for_a_neighbour_with_more_steps_to_go(
    env: ca.CellularAntsEnv, release: tuple[int, int], left: tuple[int, int], rules: dict[str, Any], move: str
) -> None:
    """``level_arrival``: three cells from its nest (on its line) a robot waits for the left
    neighbour whose own nest is one spacing west of its nest, if that neighbour has more steps
    to go than it has, even when it stands level in the line."""
    policy = CARulePolicy(env, **rules)
    first = make_obs(
        env.layout, to_nest=(23, 0), to_start=(0, 0), heading=release, right=(0, 10), right_present=1, left_present=0
    )
    decide(policy, first)
    assert bool(policy.memory.spacing_known[0]) == (release == (0, 0) and "level_arrival" in policy.additions)
    final = make_obs(
        env.layout,
        to_nest=(3, 0),
        to_start=(-20, 0),
        heading=(1, 0),
        left=left,
        right=(0, 10),
        left_present=1,
        right_present=1,
    )
    assert decide(policy, final) == (move, "formation")


def test_the_spacing_of_the_slots_is_also_heard_from_the_left_neighbour(env: ca.CellularAntsEnv) -> None:
    policy = CARulePolicy(env)
    decide(policy, make_obs(env.layout, to_nest=(23, 0), to_start=(0, 0), left=(0, -10), left_present=1))
    assert policy.memory.spacing[0].tolist() == [0, 10] and policy.memory.spacing_known[0]
    final = make_obs(env.layout, to_nest=(3, 0), to_start=(-20, 0), heading=(1, 0), left=(0, -5), left_present=1)
    assert decide(policy, final) == ("stay", "formation")


def test_level_arrival_waits_level_patience_steps_in_all_then_the_line_counts(env: ca.CellularAntsEnv) -> None:
    """A wrong spacing (nests spread unlike the starts) costs at most ``level_patience`` waits."""
    policy = CARulePolicy(env, level_patience=3)
    decide(policy, make_obs(env.layout, to_nest=(23, 0), to_start=(0, 0), right=(0, 10), right_present=1))
    final = make_obs(env.layout, to_nest=(3, 0), to_start=(-20, 0), heading=(1, 0), left=(0, -5), left_present=1)
    behind = make_obs(env.layout, to_nest=(3, 0), to_start=(-20, 0), heading=(1, 0), left=(-5, -10), left_present=1)
    # waits the line's test would make too (the neighbour behind) do not count
    assert [decide(policy, o)[0] for o in (behind, behind, final, final, final, final)] == ["stay"] * 5 + ["S"]
    assert decide(policy, behind)[0] == "stay"  # the line's test still holds


@pytest.mark.parametrize(("start_spacing", "nest_spacing"), [(2, 5), (3, 6), (6, 3)])
def test_nests_spread_unlike_the_starts_cost_level_arrival_at_most_its_patience(
    start_spacing: int, nest_spacing: int
) -> None:
    """The spacing heard at the release is the nests' only where they lie as the starts do; on
    an open map where they do not, level_arrival costs at most level_patience steps."""
    rows = [["."] * 29 for _ in range(22)]
    for k in range(5):
        rows[1][(29 - 4 * start_spacing) // 2 + k * start_spacing] = "S"
        rows[20][(29 - 4 * nest_spacing) // 2 + k * nest_spacing] = "N"
    scenario = ca.Scenario.from_ascii("\n".join("".join(r) for r in rows), n_groups=2)
    makespan = {}
    for without in ((), ("level_arrival",)):
        env = ca.parallel_env(scenario)
        metrics = rollout(env, CARulePolicy(env, seed=0, without=without), seed=0).metrics
        assert metrics["success"]
        makespan[without] = metrics["makespan"]
    assert 0 <= makespan[()] - makespan[("level_arrival",)] <= 4


def test_yields_to_a_robot_earlier_in_reading_order(env: ca.CellularAntsEnv) -> None:
    # both could enter the cell south-west of me; the robot to the west comes first
    obs = make_obs(env.layout, robot={"W": 1}, to_nest=(10, -1), to_start=(-3, 0))
    assert decide(CARulePolicy(env), obs)[0] == "stay"
    obs = make_obs(env.layout, robot={"E": 1}, to_nest=(10, -1), to_start=(-3, 0))
    assert decide(CARulePolicy(env), obs)[0] == "SW"
    obs = make_obs(env.layout, robot={"W": 1}, nest={"W": 1}, to_nest=(10, -1), to_start=(-3, 0))
    assert decide(CARulePolicy(env), obs)[0] == "SW"  # a robot on a nest has arrived: no contender


def test_a_seen_robot_is_given_way_for_seen_patience_steps(env: ca.CellularAntsEnv) -> None:
    # a robot that waits for us (e.g. one of the next subgroup, right behind) must not jam us for good
    obs = make_obs(env.layout, robot={"W": 1}, to_nest=(10, -1), to_start=(-3, 0))
    policy = CARulePolicy(env, seen_patience=3)
    assert [decide(policy, obs)[0] for _ in range(5)] == ["stay", "stay", "stay", "SW", "stay"]


@settings(max_examples=150, deadline=None)
@given(st.lists(st.integers(0, 3), min_size=9, max_size=9), st.integers(-8, 8), st.integers(-8, 8), st.integers(0, 5))
def test_never_an_illegal_action(cells: list[int], d_row: int, d_col: int, steps: int) -> None:
    env = ca.parallel_env("paper_rect")
    policy = CARulePolicy(env, seed=steps)
    layout = env.layout
    obs = np.zeros(layout.size, dtype=np.float32)
    for k, c in enumerate(cells):  # 0 free, 1 obstacle, 2 robot, 3 pheromone
        if k == 4:
            continue
        obs[layout.slices["obstacle"].start + k] = c == 1
        obs[layout.slices["robot"].start + k] = c == 2
        obs[layout.slices["pheromone"].start + k] = 7.0 * (c == 3)
    obs[layout.slices["robot"].start + 4] = 1
    obs[layout.slices["to_nest"]] = (d_row, d_col)
    obs[layout.slices["to_start"]] = (-2, 0)
    for _ in range(steps + 1):
        action = int(policy.act_batch(obs[None], np.array([0]))[0])
        assert 0 <= action <= 8
        if action:
            k = int(MOORE_OF_ACTION[action])
            assert cells[k] not in (1, 2), (cells, action)


def test_a_batch_decides_like_robots_one_by_one() -> None:
    env = ca.parallel_env("mixed/1000003")
    batch = CARulePolicy(env, seed=0)
    singles = CARulePolicy(env, seed=0)
    obs, _ = env.reset(seed=0)
    for _ in range(40):
        if not env.agents:
            break
        live = {a: obs[a] for a in env.agents}
        together = batch.act(live)
        rows = [env.possible_agents.index(a) for a in live]
        apart = {a: int(singles.act_batch(live[a][None], np.array([r]))[0]) for a, r in zip(live, rows)}
        # pheromone draws come from one generator in both, in a different order: compare the rest
        same = [a for a in live if FAMILY_NAMES[int(batch.family[env.possible_agents.index(a)])] != "pheromone"]
        assert {a: together[a] for a in same} == {a: apart[a] for a in same}
        obs, *_ = env.step(together)


def test_waiting_and_arrived_robots_stay(env: ca.CellularAntsEnv) -> None:
    policy = CARulePolicy(env)
    assert decide(policy, make_obs(env.layout, waiting=1, to_nest=(10, 0))) == ("stay", "none")
    assert decide(policy, make_obs(env.layout, arrived=1)) == ("stay", "none")


@pytest.mark.parametrize("scenario", ["paper_rect", "paper_ellipse", "paper_dynamic"])
def test_paper_scenarios_as_a_solvability_oracle(scenario: str) -> None:
    for seed in (0, 1):
        env = ca.parallel_env(scenario)
        record = rollout(env, CARulePolicy(env, seed=seed), seed)
        assert record.metrics["success"] and record.metrics["collisions"] == 0
        assert record.metrics["makespan"] <= 100
        for group in record.groups:
            assert group.arrived_together
        assert record.groups[1].communications < record.groups[0].communications
        assert record.groups[1].trail_share > 0.9


def test_bad_parameters(env: ca.CellularAntsEnv) -> None:
    with pytest.raises(ValueError, match="alpha must be >= 0.0"):
        CARulePolicy(env, alpha=-1.0)
    with pytest.raises(ValueError, match="seen_patience must be >= 0"):
        CARulePolicy(env, seen_patience=-1)
    with pytest.raises(ValueError, match="sync_distance must be an integer"):
        CARulePolicy(env, sync_distance=1.5)  # type: ignore[arg-type]
    with pytest.raises(ValueError, match="needs a cellular-ants env"):
        CARulePolicy(object())


def test_ring_tables_are_consistent() -> None:
    assert [tuple(v) for v in RING] == [(-1, 0), (-1, 1), (0, 1), (1, 1), (1, 0), (1, -1), (0, -1), (-1, -1)]
    assert RING_MOORE.tolist() == [1, 2, 5, 8, 7, 6, 3, 0]


def test_rule_sets_and_their_errors(env: ca.CellularAntsEnv) -> None:
    extended = CARulePolicy(env)
    assert extended.rules == "extended" and extended.additions == frozenset(ADDITIONS)
    paper = CARulePolicy(env, rules="paper")
    assert paper.rules == "paper" and paper.additions == frozenset()
    some = CARulePolicy(env, rules=("give_way", "jam"))
    assert some.rules == "custom" and some.additions == {"give_way", "jam"}
    assert CARulePolicy(env, without=("turn_back",)).additions == frozenset(ADDITIONS) - {"turn_back"}
    assert CARulePolicy(env, without="turn_back").additions == frozenset(ADDITIONS) - {"turn_back"}
    with pytest.raises(ValueError, match="rules must be one of 'paper', 'extended' or a collection"):
        CARulePolicy(env, rules="chapter")
    with pytest.raises(ValueError, match="rules: unknown addition 'teleport'; allowed: final_approach, "):
        CARulePolicy(env, rules=("teleport",))
    with pytest.raises(ValueError, match="without: unknown addition 'sync'"):
        CARulePolicy(env, without=("sync",))
    with pytest.raises(ValueError, match="addition 'mover_wait' needs 'look_twice'"):
        CARulePolicy(env, without=("look_twice",))


def test_the_final_approach_is_ours_and_brings_the_second_subgroup_back_in_line() -> None:
    """With the paper's rules alone (or the final-approach rule off) the second subgroup is out
    of line two steps before it arrives and does not arrive on one step; with it, it is in line."""

    def second_group(**kw: Any) -> tuple[bool, float]:
        env = ca.parallel_env("paper_rect")
        group = rollout(env, CARulePolicy(env, seed=0, **kw), 0).groups[1]
        return group.arrived_together, group.formation[min(group.arrival_steps) - 2]

    assert second_group() == (True, 0.0)
    for kw in ({"rules": "paper"}, {"without": ("final_approach",)}, {"sync_distance": 0}):
        together, deviation = second_group(**kw)
        assert not together and deviation >= 2.0


@pytest.mark.parametrize(
    ("scenario", "addition"),
    [
        ("corridors/29", "formation_bound"),
        ("large/5", "formation_bound"),
        ("large/15", "side_step"),
        ("corridors/0", "turn_back"),
        ("boxed_starts/1", "edge_join"),
        ("boxed_starts/3", "edge_join"),
        ("bays/1", "leave_nearer"),
        ("mazes/1", "wait_on_line"),
    ],
)
def test_additions_that_undo_a_deadlock(scenario: str, addition: str) -> None:
    """Training maps on which every robot gets home only with the addition on."""
    results = {}
    for without in ((), (addition,)):
        env = ca.parallel_env(scenario)
        results[without] = rollout(env, CARulePolicy(env, seed=0, without=without), 0).metrics["success"]
    assert results == {(): True, (addition,): False}


#: The additions since each revision of the CA rules that the leaderboard logged.
SINCE = {"0.11": ("leave_nearer", "wait_on_line", "level_arrival"), "0.12": ("level_arrival",)}


@pytest.mark.parametrize(
    ("revision", "scenario", "logged"),
    [
        # (robots home, makespan, refused moves, slot swaps, path length) as the leaderboard logged them
        ("0.11", "traps/1000005", (1.0, 108, 2, 14, 494.923882)),
        ("0.11", "mazes/1000003", (1.0, 177, 2, 51, 1076.847763)),
        ("0.11", "rooms/1000001", (0.5, 140, 0, 29, 868.215295)),
        ("0.11", "bays/1000000", (0.8, 110, 1, 2, 397.911688)),
        ("0.11", "crossings/1000002", (1.0, 34, 0, 0, 287.39697)),
        ("0.12", "traps/1000005", (1.0, 96, 2, 18, 487.592929)),
        ("0.12", "mazes/1000003", (1.0, 157, 3, 52, 1035.600072)),
        ("0.12", "rooms/1000001", (0.5, 140, 3, 20, 779.813275)),
        ("0.12", "bays/1000000", (1.0, 68, 0, 0, 302.112698)),
    ],
)
def test_without_the_additions_since_a_revision_the_rules_play_its_logged_episodes(
    revision: str, scenario: str, logged: tuple[float, ...]
) -> None:
    """The migration paths of the CHANGELOG (0.12, 0.13): without the additions made since a
    revision the extended rules play held-out episodes exactly as the leaderboard logged them."""
    env = ca.parallel_env(scenario)
    m = rollout(env, CARulePolicy(env, seed=0, without=SINCE[revision]), 0).metrics
    assert (m["success_rate"], m["makespan"], m["collisions"], m["swaps"], round(m["path_length"], 6)) == logged


def test_a_wall_joins_the_edge_when_its_cell_is_an_edge_cell_or_touches_one() -> None:
    from cellular_ants_env.policies.ca_rules import wall_joins_edge
    from cellular_ants_env.policies.rules import RING

    ring = [tuple(v) for v in RING.tolist()]
    north, north_east, east, south = (ring.index(c) for c in ((-1, 0), (-1, 1), (0, 1), (1, 0)))
    top = np.zeros((1, 8), dtype=bool)
    top[0, [ring.index((-1, -1)), north, north_east]] = True  # the edge is the row above the robot
    # by hand: the wall cell east (0, 1) touches the edge cell (-1, 1); south (1, 0) touches none;
    # north is an edge cell itself; no wall (-1) joins nothing
    got = [bool(wall_joins_edge(top, np.array([w]))[0]) for w in (east, south, north, -1)]
    assert got == [True, False, True, False]


def test_the_frame_reads_2_on_bodies_too() -> None:
    env = ca.parallel_env("paper_rect", backend="physics")
    obs, _ = env.reset(seed=0)
    env.step({a: 0 for a in env.agents})
    obs, *_ = env.step({a: 0 for a in env.agents})
    cells = env.layout.get(obs["robot_0"], "obstacle").reshape(3, 3)
    assert cells[0].tolist() == [2.0, 2.0, 2.0] and cells[1:].max() <= 1.0


def test_a_trap_is_left_by_following_its_wall_to_the_end() -> None:
    """A V cupping the centre robots and a U holding the whole line, away from the grid's edge: the
    extended rules turn back only along the frame, so every robot climbs out; turning back at the
    obstacle's own walls, as the rules did before, left robots in the cup."""
    for scenario in ("traps/0", "traps/1000000"):
        env = ca.parallel_env(scenario)
        assert rollout(env, CARulePolicy(env, seed=0), 0).metrics["success"]


def test_the_frame_reads_2_and_obstacles_1() -> None:
    env = ca.parallel_env("paper_rect")
    obs, _ = env.reset(seed=0)
    layout = env.layout
    cells = layout.get(obs["robot_0"], "obstacle").reshape(3, 3)  # robot_0 starts at (0, 2), row 0
    assert cells[0].tolist() == [2.0, 2.0, 2.0] and cells[1:].max() <= 1.0
    assert layout.bounds()[1][layout.slices["obstacle"]].tolist() == [2.0] * 9


def test_waiting_for_a_still_neighbour_on_the_final_approach() -> None:
    """On the final approach a neighbour that stands still waits for the line itself: waiting for
    it keeps the second Webots subgroup arriving on one step (not waiting split it 107 / 118)."""
    env = ca.parallel_env("webots_rect")
    groups = rollout(env, CARulePolicy(env, seed=0), 0).groups
    assert [g.arrived_together for g in groups] == [True, True]
