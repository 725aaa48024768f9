"""The timing helpers behind ``cellular-ants bench`` and benchmarks/throughput.py run (no timings are asserted)."""

from __future__ import annotations

import math

from cellular_ants_env.speed import api_seconds_per_step, raw_seconds_per_step


def test_the_timing_helpers_run_past_an_episode_end() -> None:
    # paper_rect ends after 100 steps: the API helper resets, the raw one never truncates
    for helper in (api_seconds_per_step, raw_seconds_per_step):
        for swaps in (True, False):
            seconds = helper("paper_rect", 150, 0, swaps=swaps)
            assert math.isfinite(seconds) and seconds > 0
