"""Scenario validation, ASCII maps, presets and procedural families."""

from __future__ import annotations

import subprocess
import sys

import numpy as np
import pytest

from cellular_ants_env import FAMILIES, PRESETS, Ellipse, MovingObstacle, Rect, Scenario, get_scenario
from cellular_ants_env.core.distance import component_labels
from cellular_ants_env.scenarios import HELDOUT_SEEDS, TRAIN_SEEDS

SMALL = """
S.S
...
N.N
"""


def small(**kwargs: object) -> Scenario:
    base: dict[str, object] = {
        "name": "t",
        "height": 4,
        "width": 3,
        "starts": ((0, 0), (0, 2)),
        "nests": (((3, 0), (3, 2)),),
    }
    base.update(kwargs)
    return Scenario(**base)  # type: ignore[arg-type]


def test_from_ascii_matches_slots_left_to_right_and_puts_later_groups_behind() -> None:
    s = Scenario.from_ascii("..S.S\n.....\n.....\nN...N", n_groups=2, release_interval=3)
    assert s.starts == ((0, 2), (0, 4))
    assert s.nests == (((3, 0), (3, 4)), ((2, 0), (2, 4)))
    assert s.release_steps.tolist() == [0, 0, 3, 3]
    assert (s.levels, s.evaporation_period, s.max_steps) == (10, 10, 100)


@pytest.mark.parametrize(
    ("text", "kwargs", "message"),
    [
        ("S.\nN.\nx.", {}, "character 'x' at row 2, col 0"),
        ("SS\nN.", {}, "as many 'S' as 'N'"),
        ("S..\nN.", {}, "row 1 has 2 characters"),
        ("S\nN", {"n_groups": 2}, "group 1's nest"),
        ("S#\n##\n#N", {"n_groups": 1}, "cannot be reached"),
        ("S.\nN.", {"n_groups": 1, "levels": -1}, "Scenario.levels must be >= 1, got -1"),
        ("S.\nN.", {"n_groups": 1, "evaporation_period": 0}, "Scenario.evaporation_period must be >= 1"),
        ("S.\n..\nN.", {"n_groups": 2, "release_interval": 60, "max_steps": 50}, "release_interval=60"),
        ("", {}, "no map rows"),
    ],
)
def test_from_ascii_rejects_bad_maps_naming_the_problem(text: str, kwargs: dict[str, object], message: str) -> None:
    with pytest.raises(ValueError, match=message.replace("(", r"\(").replace(")", r"\)")):
        Scenario.from_ascii(text, **kwargs)  # type: ignore[arg-type]


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"height": 0}, "Scenario.height must be >= 1, got 0"),
        ({"starts": ((0, 0), (0, 0))}, "same cell"),
        ({"starts": ((0, 0), (0, 9))}, "lies off the 4 x 3 grid"),
        ({"nests": (((3, 0),),)}, "one nest per formation slot"),
        ({"nests": (((3, 0), (0, 2)),)}, "same cell"),
        ({"obstacles": (Rect(3, 0, 1, 1),)}, "lies on a static obstacle"),
        ({"obstacles": (Rect(2, 0, 1, 3),)}, "cannot be reached"),
        ({"obstacles": ("box",)}, "must be a Rect or an Ellipse"),
        ({"max_steps": 2.5}, "Scenario.max_steps must be an integer"),
        ({"starts": [(0, 0), (0, True)]}, r"\(row, col\) pair of integers"),
        ({"moving_obstacles": (MovingObstacle(Rect(1, 1, 1, 1), ((0, 5),)),)}, "leaves the 4 x 3 grid"),
        ({"moving_obstacles": (MovingObstacle(Rect(2, 0, 1, 1), ((-2, 0),)),)}, "keep clear of start and nest"),
    ],
)
def test_invalid_scenarios_raise_value_error_naming_the_field(kwargs: dict[str, object], message: str) -> None:
    with pytest.raises(ValueError, match=message):
        small(**kwargs)


@pytest.mark.parametrize(
    ("make", "message"),
    [
        (lambda: Rect(0, 0, 0, 2), "Rect.height must be >= 1"),
        (lambda: Ellipse(1.0, 1.0, -1.0, 2.0), "Ellipse.radius_rows must be > 0"),
        (lambda: Ellipse(float("nan"), 1.0, 1.0, 2.0), "Ellipse.row must be a finite number"),
        (lambda: MovingObstacle(Rect(0, 0, 1, 1), ((0, 1),), period=0), "MovingObstacle.period must be >= 1"),
        (lambda: MovingObstacle(Rect(0, 0, 1, 1), ((0, 1),), mode="zigzag"), "'bounce', 'loop'"),  # type: ignore[arg-type]
        (lambda: MovingObstacle(Rect(0, 0, 1, 1), ()), "at least one"),
    ],
)
def test_invalid_shapes_raise(make: object, message: str) -> None:
    with pytest.raises(ValueError, match=message):
        make()  # type: ignore[operator]


def test_rasterisation_of_rect_and_ellipse() -> None:
    assert Rect(1, 2, 2, 3).mask(4, 6).sum() == 6
    assert Rect(-1, -1, 2, 2).mask(3, 3).tolist()[0] == [True, False, False]  # cut at the edge
    disc = Ellipse(2.0, 2.0, 1.0, 1.0).mask(5, 5)
    assert disc.sum() == 5 and disc[2, 2] and disc[1, 2] and not disc[1, 1]


def test_moving_obstacle_tracks_bounce_and_loop() -> None:
    bounce = MovingObstacle(Rect(0, 0, 1, 1), ((0, 3),), mode="bounce").track()
    assert bounce.tolist() == [[0, 0], [0, 1], [0, 2], [0, 3], [0, 2], [0, 1]]
    loop = MovingObstacle(Rect(0, 0, 1, 1), ((0, 2), (2, 2)), mode="loop").track()
    assert loop.tolist() == [[0, 0], [0, 1], [0, 2], [1, 2], [2, 2], [1, 1]]
    steps = np.abs(np.diff(np.vstack([loop, loop[:1]]), axis=0)).max(axis=1)
    assert steps.tolist() == [1] * len(loop)  # one Moore move between consecutive positions


@pytest.mark.parametrize("name", [p for p in PRESETS if p.startswith("paper_")])
def test_paper_presets_have_the_papers_parameters(name: str) -> None:
    s = get_scenario(name)
    assert (s.height, s.width) == (21, 25)
    assert (s.n_groups, s.group_size, s.release_interval) == (2, 5, 25)
    assert (s.levels, s.evaporation_period, s.max_steps) == (10, 10, 100)
    assert all(r == 0 for r, _ in s.starts)  # the first row
    assert s.static_mask.any()
    assert (len(s.moving_obstacles) > 0) == (name == "paper_dynamic")


@pytest.mark.parametrize("name", ["webots_rect", "webots_circle", "webots_dynamic"])
def test_webots_presets_have_the_papers_setting(name: str) -> None:
    s = get_scenario(name)
    assert (s.height, s.width) == (70, 70)  # 140 cm in cells of 2 cm
    assert (s.n_groups, s.group_size) == (2, 5)
    rows = {r for r, _ in s.starts}
    assert len(rows) == 1  # a straight line
    cols = [c for _, c in s.starts]
    assert min(np.diff(cols)) * 20 >= 74 + 4  # bodies of 74 mm never overlap at the start
    assert s.static_mask.any()
    assert (len(s.moving_obstacles) > 0) == (name == "webots_dynamic")


def test_unknown_scenario_lists_the_allowed_names() -> None:
    with pytest.raises(ValueError, match="allowed: paper_rect, paper_ellipse, paper_dynamic"):
        get_scenario("paper_triangle")
    with pytest.raises(ValueError, match="is a family"):
        get_scenario("rects")
    with pytest.raises(ValueError, match="seed after '/'"):
        get_scenario("rects/abc")


def test_seed_ranges_are_disjoint() -> None:
    for family in FAMILIES.values():
        assert set(family.train_seeds).isdisjoint(family.heldout_seeds)
    assert TRAIN_SEEDS.stop <= HELDOUT_SEEDS.start


@pytest.mark.parametrize("family", list(FAMILIES))
def test_families_are_deterministic_and_solvable(family: str) -> None:
    maker = FAMILIES[family]
    train = range(5) if maker.trainable else range(0)  # an out-of-distribution family has no training maps
    for seed in [*train, *range(HELDOUT_SEEDS.start, HELDOUT_SEEDS.start + 20)]:
        a, b = maker.make(seed), maker.make(seed)
        assert a == b
        blocked = a.static_mask | a.swept()
        labels = component_labels(~blocked)
        for (sr, sc), (nr, nc) in zip(a.robot_starts.tolist(), a.robot_nests.tolist()):
            assert labels[sr, sc] >= 0 and labels[sr, sc] == labels[nr, nc]
    seeds = range(HELDOUT_SEEDS.start, HELDOUT_SEEDS.start + 20)
    assert len({maker.make(s).to_ascii() for s in seeds}) > 10  # seeds give different maps
    if family == "moving":
        assert all(maker.make(s).moving_obstacles for s in range(10))


def test_family_maps_are_the_same_in_a_fresh_process() -> None:
    code = "from cellular_ants_env import FAMILIES; print(FAMILIES['mixed'].make(1000007).to_ascii())"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
    assert out.strip() == FAMILIES["mixed"].make(1000007).to_ascii()


def test_family_seed_out_of_range_is_an_error() -> None:
    for seed in (HELDOUT_SEEDS.stop, 1_999_999, 2_010_000):
        with pytest.raises(ValueError, match=r"rects seed must lie in one of the seed ranges \(training 0..999999, "):
            FAMILIES["rects"].make(seed)
    with pytest.raises(ValueError, match="rects seed must be >= 0"):
        FAMILIES["rects"].make(-1)
    assert FAMILIES["rects"].make(2_000_000).name == "rects/2000000"  # validation maps exist


def test_to_ascii_round_trip() -> None:
    s = Scenario.from_ascii(SMALL, n_groups=1)
    assert Scenario.from_ascii(s.to_ascii(), n_groups=1) == s
