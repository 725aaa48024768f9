"""Property-based checks of the public entry points: any bad input raises a ``ValueError``
whose message names the field (never another exception, never a silent acceptance)."""

from __future__ import annotations

from typing import Any

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import cellular_ants_env as ca
from cellular_ants_env.cli import main

FAST = settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
NOT_AN_INT = st.one_of(
    st.floats(allow_nan=True), st.text(max_size=3), st.none(), st.booleans(), st.lists(st.integers())
)

BOUNDS = {
    "levels": (1, 1000),
    "evaporation_period": (1, 10_000),
    "max_steps": (26, 10_000_000),  # paper_rect releases its second group at step 25
    "max_cycles": (1, 10_000_000),
    "radio_range": (1, 2048),
}


@FAST
@given(field=st.sampled_from(sorted(BOUNDS)), value=st.one_of(st.integers(), NOT_AN_INT))
def test_integer_options_are_checked_and_the_error_names_them(field: str, value: Any) -> None:
    low, high = BOUNDS[field]
    fits = isinstance(value, int) and not isinstance(value, bool) and low <= value <= high
    fits |= value is None and field in ("max_cycles", "radio_range")  # the default: the scenario's, unlimited
    try:
        ca.parallel_env("paper_rect", **{field: value})
    except ValueError as err:
        assert not fits and field in str(err), str(err)
    else:
        assert fits, f"{field}={value!r} was accepted"


@FAST
@given(text=st.text(alphabet=".#SNx \n\t²", max_size=60), groups=st.integers(1, 3))
def test_any_ascii_map_text_gives_a_scenario_or_a_from_ascii_error(text: str, groups: int) -> None:
    try:
        scenario = ca.Scenario.from_ascii(text, n_groups=groups)
    except ValueError as err:
        assert str(err).startswith(("from_ascii", "Scenario")), str(err)
    else:
        assert scenario.n_robots == groups * len(scenario.starts) and scenario.height >= 1


@pytest.fixture(scope="module")
def env() -> ca.CellularAntsEnv:
    return ca.parallel_env("paper_rect")


@FAST
@given(value=st.one_of(st.integers(-(2**70), 2**70), NOT_AN_INT, st.integers(0, 8).map(np.int16)))
def test_an_action_is_an_integer_in_0_to_8_or_an_error_naming_the_agent(env: ca.CellularAntsEnv, value: Any) -> None:
    env.reset(seed=0)
    actions: dict[str, Any] = dict.fromkeys(env.agents, 0)
    actions["robot_2"] = value
    ok = isinstance(value, (int, np.integer)) and not isinstance(value, bool) and 0 <= value <= 8
    try:
        env.step(actions)
    except ValueError as err:
        assert not ok and "actions['robot_2'] must be an integer in 0..8" in str(err)
    else:
        assert ok


@FAST
@given(
    option=st.sampled_from(["--steps", "--fps"]),
    value=st.one_of(st.integers(-5, 0), st.text(alphabet="ab.-", min_size=1, max_size=3)),
)
def test_cli_counts_must_be_positive_and_the_error_names_the_option(
    option: str, value: Any, capsys: pytest.CaptureFixture[str]
) -> None:
    command = "bench" if option == "--steps" else "demo"
    with pytest.raises(SystemExit) as exit_info:
        main([command, f"{option}={value}"])
    err = capsys.readouterr().err
    assert exit_info.value.code == 2 and f"argument {option}: must be an integer >= 1" in err


JSON = st.recursive(
    st.one_of(st.none(), st.booleans(), st.integers(), st.floats(), st.text(max_size=5)),
    lambda inner: st.one_of(st.lists(inner, max_size=3), st.dictionaries(st.text(max_size=5), inner, max_size=3)),
    max_leaves=8,
)
RECORD_FIELDS = st.sampled_from(["protocol", "policy", "checkpoint", "suite", "scenario", "seed", "backend", "metrics"])


@FAST
@given(
    changes=st.dictionaries(RECORD_FIELDS, JSON, max_size=3),
    metrics=st.dictionaries(st.sampled_from(["success", "collisions", "makespan", "success_rate"]), JSON, max_size=4),
)
def test_any_record_is_accepted_whole_or_refused_with_a_log_error(
    changes: dict[str, Any], metrics: dict[str, Any]
) -> None:
    from cellular_ants_env.evaluation.log import LogError, check_record

    record: dict[str, Any] = {
        "protocol": "4", "policy": "greedy", "checkpoint": None, "suite": "paper", "scenario": "paper_rect",
        "seed": 0, "backend": "grid", "metrics": {"success": True, "collisions": 0, **metrics},
    }  # fmt: skip
    record.update(changes)
    try:
        checked = check_record(record, "line 1")
    except LogError as err:
        assert str(err).startswith("line 1") and "\n" not in str(err)
    else:  # what the tables read is there and of its type
        m = checked["metrics"]
        assert isinstance(m["success"], bool) and not isinstance(m["collisions"], bool)
        assert np.isfinite(m["collisions"]) and isinstance(checked["policy"], str) and checked["seed"] >= 0


@FAST
@given(
    waypoints=st.lists(st.tuples(st.integers(-9, 9), st.integers(-9, 9)), min_size=1, max_size=4),
    row=st.integers(-3, 12),
    col=st.integers(-3, 12),
    size=st.tuples(st.integers(1, 4), st.integers(1, 4)),
    period=st.integers(-1, 4),
    mode=st.sampled_from(["bounce", "loop", "spin"]),
)
def test_any_mover_gives_a_scenario_or_a_named_value_error(
    waypoints: list[tuple[int, int]], row: int, col: int, size: tuple[int, int], period: int, mode: str
) -> None:
    from cellular_ants_env.core.geometry import MovingObstacle, Rect

    try:
        mover = MovingObstacle(Rect(row, col, *size), tuple(waypoints), period=period, mode=mode)  # type: ignore[arg-type]
        scenario = ca.Scenario("t", 10, 10, ((0, 0),), (((9, 9),),), moving_obstacles=(mover,))
    except ValueError as err:
        assert str(err).startswith(("MovingObstacle", "Scenario")), str(err)
    else:
        track, cells = scenario.moving_tracks[0]
        assert len(track) == mover.track_length() and (cells >= 0).all() and (cells < 10).all()
        assert not scenario.swept()[0, 0] and not scenario.swept()[9, 9]


@FAST
@given(
    entries=st.dictionaries(
        st.sampled_from(["policy.pth", "data", "pytorch_variables.pth", "_stable_baselines3_version", "x"]),
        st.binary(max_size=64),
        max_size=4,
    )
)
def test_any_zip_is_a_checkpoint_or_one_checkpoint_error(tmp_path_factory: Any, entries: dict[str, bytes]) -> None:
    pytest.importorskip("torch")
    import zipfile

    from cellular_ants_env.training.checkpoint import CheckpointError, read_checkpoint

    path = tmp_path_factory.mktemp("zips") / "x.zip"
    with zipfile.ZipFile(path, "w") as archive:
        for name, content in entries.items():
            archive.writestr(name, content)
    with pytest.raises(CheckpointError) as err:
        read_checkpoint(path)
    assert str(path) in str(err.value) and "\n" not in str(err.value)
