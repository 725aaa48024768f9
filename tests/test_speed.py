"""The timing helpers behind ``cellular-ants bench`` and benchmarks/throughput.py run (no timings are asserted)."""

from __future__ import annotations

import math
from pathlib import Path

import pytest

from cellular_ants_env.speed import (
    api_seconds_per_step,
    cpu_caches,
    describe_machine,
    floor_seconds_per_step,
    machine,
    raw_seconds_per_step,
    user_loop_seconds_per_step,
)


def test_the_timing_helpers_run_past_an_episode_end() -> None:
    # paper_rect ends after 100 steps: the API helper resets, the raw one never truncates
    for helper in (api_seconds_per_step, raw_seconds_per_step):
        for swaps in (True, False):
            seconds = helper("paper_rect", 150, 0, swaps=swaps)
            assert math.isfinite(seconds) and seconds > 0


def test_progress_is_reported_every_thousand_steps() -> None:
    seen: list[int] = []
    assert api_seconds_per_step("paper_rect", 2_500, 0, progress=seen.append) > 0
    assert seen == [1_000, 2_000]


def test_bench_says_what_it_times_before_it_starts(capsys: pytest.CaptureFixture[str]) -> None:
    from cellular_ants_env.cli import main

    assert main(["bench", "--steps", "50"]) == 0
    captured = capsys.readouterr()
    assert captured.err.startswith("timing 50 steps of paper_rect (10 robots) ...")
    assert "env-steps/s" in captured.out and "infos=fresh" in captured.out


def test_bench_times_in_place_infos_and_refuses_other_modes(capsys: pytest.CaptureFixture[str]) -> None:
    from cellular_ants_env.cli import main

    assert main(["bench", "--steps", "50", "--infos", "in_place"]) == 0
    assert "infos=in_place" in capsys.readouterr().out
    with pytest.raises(SystemExit):
        main(["bench", "--infos", "shared"])
    assert "invalid choice: 'shared' (choose from 'fresh', 'in_place')" in capsys.readouterr().err


def test_the_floor_and_the_user_loop_run_on_small_and_large_teams() -> None:
    for scenario in ("paper_rect", "open_40x40_r100"):
        for helper in (floor_seconds_per_step, user_loop_seconds_per_step):
            seconds = helper(scenario, 150, 0)  # paper_rect's episode is 100 steps: the loop's is longer
            assert math.isfinite(seconds) and seconds > 0


def test_the_machine_record_names_cpu_caches_and_load(tmp_path: Path) -> None:
    facts = machine()
    assert {"python", "numpy", "platform", "cpu", "caches", "cpus", "load"} <= facts.keys()
    line = describe_machine({"cpu": "X", "caches": {"L1d": "32K", "L2": "512K", "L3": "16M"}, "cpus": 2, "load": 1.25})
    assert line == "machine: X (L2 512K, L3 16M), 2 CPUs, load 1.2"
    assert describe_machine({"python": "3.11"}) == ""  # an older record without the CPU model
    for level, kind, size in (("1", "Data", "32K"), ("1", "Instruction", "64K"), ("2", "Unified", "1M")):
        folder = tmp_path / f"index{len(list(tmp_path.iterdir()))}"
        folder.mkdir()
        for name, value in (("level", level), ("type", kind), ("size", size)):
            (folder / name).write_text(value + "\n")
    assert cpu_caches(tmp_path) == {"L1d": "32K", "L1i": "64K", "L2": "1M"}
    assert cpu_caches(tmp_path / "missing") == {}
