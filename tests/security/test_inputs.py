"""Bad input at the public entry points gets an error naming the field, before any work."""

from __future__ import annotations

import copy
import pickle
from typing import Any

import numpy as np
import pytest

import cellular_ants_env as ca
from cellular_ants_env.cli import main


@pytest.mark.parametrize("seed", [True, -1, "1", 2.0, np.bool_(False)])
def test_reset_takes_only_non_negative_integer_seeds(seed: Any) -> None:
    env = ca.parallel_env("paper_rect")
    with pytest.raises(ValueError, match="seed must be a non-negative integer or None"):
        env.reset(seed=seed)
    env.reset(seed=np.int64(3))  # numpy integers are fine


def test_a_choice_given_as_an_array_is_refused() -> None:
    with pytest.raises(ValueError, match=r"progress must be one of 'auto', 'geodesic', 'chebyshev'; got array"):
        ca.parallel_env("paper_rect", progress=np.array(["auto"]))


@pytest.mark.parametrize("name", ["mixed/²", "mixed/١٢", "rects/-1", "open_١٠x١٠_r1"])
def test_scenario_names_take_ascii_digits_only(name: str) -> None:
    with pytest.raises(ValueError, match="seed after '/' must be a non-negative integer|unknown scenario"):
        ca.get_scenario(name)


def test_a_description_must_be_text() -> None:
    with pytest.raises(ValueError, match="Scenario.description must be a string, got 5"):
        ca.Scenario.from_ascii("S\n.\nN", description=5)


def test_a_blank_line_inside_a_map_is_an_error_naming_it() -> None:
    with pytest.raises(ValueError, match="line 3 is blank inside the map"):
        ca.Scenario.from_ascii("S.S\n...\n\n...\nN.N")


def test_a_row_indented_unlike_the_others_is_an_error_naming_it() -> None:
    with pytest.raises(ValueError, match="line 2 starts with white space"):
        ca.Scenario.from_ascii("S.S\n ...\n...\nN.N")


def test_a_map_indented_as_a_whole_and_blank_lines_around_it_are_fine() -> None:
    indented = ca.Scenario.from_ascii("\n\n    S.S\n    .#.\n    N.N\n\n")
    plain = ca.Scenario.from_ascii("S.S\n.#.\nN.N")
    assert indented.to_ascii() == plain.to_ascii() and indented.height == 3


def test_a_large_map_parses_to_the_same_cells() -> None:
    rng = np.random.default_rng(0)
    grid = np.where(rng.random((600, 700)) < 0.1, "#", ".")
    grid[0, 1], grid[0, 5], grid[-1, 1], grid[-1, 5] = "S", "S", "N", "N"
    scenario = ca.Scenario.from_ascii("\n".join("".join(row) for row in grid), n_groups=1)
    assert scenario.to_ascii().split("\n") == ["".join(row) for row in grid]
    with pytest.raises(ValueError, match=r"character 'x' at row 599, col 699"):
        grid[-1, -1] = "x"
        ca.Scenario.from_ascii("\n".join("".join(row) for row in grid), n_groups=1)


def test_the_physics_env_says_it_cannot_be_pickled_and_the_grid_env_can() -> None:
    env = ca.parallel_env("paper_rect", backend="physics")
    env.reset(seed=0)
    for attempt in (pickle.dumps, copy.deepcopy):
        with pytest.raises(TypeError, match="cannot be pickled or deep-copied.*make a new env"):
            attempt(env)
    grid = ca.parallel_env("paper_rect")
    grid.reset(seed=0)
    assert np.array_equal(pickle.loads(pickle.dumps(grid)).state(), grid.state())


@pytest.mark.parametrize(
    ("argv", "message"),
    [
        (["bench", "--steps", "0"], "--steps: must be an integer >= 1, got 0"),
        (["evaluate", "--scenario", "paper_rect", "--episodes", "0"], "--episodes: must be an integer >= 1"),
        (["render", "--out", "x.txt"], "--out: must end in one of .gif, .mp4"),
        (["demo", "--fps", "-2"], "--fps: must be an integer >= 1"),
    ],
)
def test_cli_arguments_are_checked_before_anything_runs(
    argv: list[str], message: str, capsys: pytest.CaptureFixture[str]
) -> None:
    with pytest.raises(SystemExit) as exit_info:
        main(argv)
    err = capsys.readouterr().err
    assert exit_info.value.code == 2 and message in err and "Traceback" not in err


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"scenario": "open_100000x100000_r1"}, "open grid height must be <= 2048, got 100000"),
        ({"scenario": "open_5000x5000_r1"}, "open grid height must be <= 2048, got 5000"),
        ({"scenario": "open_64x64_r200000"}, "open grid robots must be <= 100000"),
        ({"levels": 2**31}, "Scenario.levels must be <= 1000"),
        ({"levels": 1000, "evaporation_period": 10_001}, "Scenario.evaporation_period must be <= 10000"),
        ({"levels": 1000, "evaporation_period": 1001}, "levels x evaporation_period = 1001000 is more than"),
        ({"max_steps": 10**8}, "Scenario.max_steps must be <= 10000000"),
        ({"max_cycles": 10**8}, "max_cycles must be <= 10000000"),
        ({"radio_range": 10**6}, "radio_range must be <= 2048"),
        ({"backend": "physics", "physics": {"step_seconds": 1e6}}, r"physics.step_seconds must be <= 60, got 1e\+06"),
        ({"backend": "physics", "physics": {"cell_mm": 1e6}}, r"physics.cell_mm must be <= 1000, got 1e\+06"),
        (
            {"backend": "physics", "physics": {"control_period": 1e9}},
            r"physics.control_period must be <= 0.1, got 1e\+09",
        ),
        ({"memory_budget": 0}, "memory_budget must be > 0"),
    ],
)
def test_sizes_and_durations_have_upper_bounds_named_in_the_error(kwargs: dict[str, Any], message: str) -> None:
    with pytest.raises(ValueError, match=message):
        ca.parallel_env(**kwargs)


def test_levels_must_fit_the_int16_state_codes() -> None:
    rows = ["S" * 2 + "." * 998] + ["." * 1000] * 3 + ["N" * 2 + "." * 998]
    big_team = ca.Scenario.from_ascii("\n".join(rows), n_groups=1)
    assert big_team.n_robots == 2
    with pytest.raises(ValueError, match=r"Scenario.levels must be <= 1000"):
        ca.Scenario.from_ascii("\n".join(rows), n_groups=1, levels=32760)


def test_a_scenario_over_the_memory_budget_is_refused_before_it_is_built() -> None:
    with pytest.raises(ValueError, match=r"needs about .* GiB, more than memory_budget=0.001 GiB; allowed: raise"):
        ca.parallel_env("open_512x512_r100", memory_budget=0.001)
    # two distance fields per robot (the scenario's, 512^2 x 4 B, and the world's, 514^2 x 4 B):
    # 10,000 x (1,048,576 + 1,056,784) B = 19.6 GiB (the rest is under 0.01 GiB)
    with pytest.raises(ValueError, match=r"needs about 19.6 GiB.*or progress='chebyshev'"):
        ca.parallel_env("open_512x512_r10000", progress="geodesic")
    ca.parallel_env("open_256x256_r1000")  # "auto" falls back to Chebyshev distances: fits


@pytest.mark.parametrize(
    "actions",
    [np.ones(20, dtype=bool), ["N"] * 20, [None] * 20, np.full(20, np.nan), np.full(20, 1.5), np.zeros(19, int)],
)
def test_the_vector_env_refuses_actions_that_are_no_integers(actions: Any) -> None:
    pytest.importorskip("stable_baselines3")
    from cellular_ants_env.training.vec_env import CellularAntsVecEnv

    vec = CellularAntsVecEnv("paper_rect", n_envs=2, seed=0)
    vec.reset()
    with pytest.raises(ValueError, match=r"actions must hold 20 integers in 0..8 \(one per slot\)"):
        vec.step_async(actions)
    vec.step_async(np.zeros(20, dtype=np.uint8))  # any integer dtype; SB3 also sends whole floats
    vec.step_async(np.full(20, 3.0))


@pytest.mark.parametrize(
    "argv",
    [
        ["bench", "--steps", "0"],
        ["evaluate", "--policy", "nobody"],
        ["leaderboard", "--out", "/dev/zero/x", "--quick"],
        ["render", "--episode", "/dev/null/x"],
        ["render", "--episode", "/dev/zero"],
    ],
)
def test_cli_errors_are_one_line_on_stderr(argv: list[str], capsys: pytest.CaptureFixture[str]) -> None:
    with pytest.raises(SystemExit) as exit_info:
        main(argv)
    captured = capsys.readouterr()
    assert exit_info.value.code == 2 and captured.out == ""
    assert len(captured.err.strip().splitlines()) == 1 and "error:" in captured.err
