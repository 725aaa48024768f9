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
