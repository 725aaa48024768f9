"""The timing helpers behind ``cellular-ants bench`` and benchmarks/throughput.py run (no timings are asserted)."""

from __future__ import annotations

import math

import pytest

from cellular_ants_env.speed import api_seconds_per_step, raw_seconds_per_step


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
    assert "env-steps/s" in captured.out
