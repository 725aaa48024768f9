"""Throughput of the grid backend: env-steps/s and agent-steps/s with random actions.

Measures each scenario through the PettingZoo ``ParallelEnv`` API (dicts in and out, resets
included when an episode ends) and through the raw simulation (integer arrays), then the
raw step cost as the grid grows at a fixed robot count and as the robot count grows on a
fixed grid. Scenarios come from the registry. Medians over repeats; writes JSON to
``benchmarks/results/throughput.json`` and prints Markdown tables.

    python benchmarks/throughput.py            # full run (about 5 minutes)
    python benchmarks/throughput.py --quick    # a few seconds
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import statistics
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np

import cellular_ants_env as ca
from cellular_ants_env.files import write_text
from cellular_ants_env.speed import api_seconds_per_step, raw_seconds_per_step

API_CASES = ("paper_rect", "open_70x70_r10", "open_256x256_r100", "open_256x256_r1000")
AREA_CASES = ("open_32x32_r100", "open_64x64_r100", "open_128x128_r100", "open_256x256_r100", "open_512x512_r100")
ROBOT_CASES = ("open_256x256_r10", "open_256x256_r100", "open_256x256_r1000", "open_256x256_r10000")
RESULTS = Path(__file__).resolve().parent / "results" / "throughput.json"


time_api, time_raw = api_seconds_per_step, raw_seconds_per_step


def median_time(fn: Any, scenario: str, steps: int, repeats: int, swaps: bool = True) -> float:
    fn(scenario, max(10, steps // 10), 0, swaps)  # warm-up
    return statistics.median(fn(scenario, steps, r, swaps) for r in range(repeats))


def steps_for(n_robots: int, budget: int) -> int:
    return max(50, budget // max(n_robots, 100))


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--quick", action="store_true", help="short run (a few seconds)")
    parser.add_argument("--repeats", type=int, default=None, help="repeats per measurement (median)")
    parser.add_argument("--out", type=Path, default=RESULTS, help=f"JSON output (default {RESULTS})")
    args = parser.parse_args(argv)
    repeats = args.repeats or (3 if args.quick else 7)
    budget = 200_000 if args.quick else 2_000_000  # agent-steps per measurement

    rows = []
    for name in API_CASES:
        n = ca.get_scenario(name).n_robots
        steps = steps_for(n, budget)
        row: dict[str, Any] = {"scenario": name, "robots": n, "steps": steps}
        for swaps, suffix in ((True, ""), (False, "_no_swaps")):
            api = median_time(time_api, name, steps, repeats, swaps)
            raw = median_time(time_raw, name, steps, repeats, swaps)
            row[f"api_env_steps_per_s{suffix}"] = 1 / api
            row[f"api_agent_steps_per_s{suffix}"] = n / api
            row[f"raw_env_steps_per_s{suffix}"] = 1 / raw
            row[f"raw_agent_steps_per_s{suffix}"] = n / raw
        rows.append(row)
    scaling = []
    for name in dict.fromkeys(AREA_CASES + ROBOT_CASES):
        s = ca.get_scenario(name)
        raw = median_time(time_raw, name, steps_for(s.n_robots, budget // 4), repeats, swaps=False)
        scaling.append(
            {"scenario": name, "cells": s.height * s.width, "robots": s.n_robots, "raw_us_per_step": raw * 1e6}
        )

    payload = {
        "machine": {
            "python": sys.version.split()[0],
            "numpy": np.__version__,
            "platform": platform.platform(),
            "cpus": os.cpu_count(),
        },
        "date": time.strftime("%Y-%m-%d %H:%M:%S"),
        "repeats": repeats,
        "throughput": rows,
        "scaling": scaling,
    }
    write_text(args.out, json.dumps(payload, indent=2))
    for suffix, title in (("", "default (slot swaps on)"), ("_no_swaps", "slot_swaps=False")):
        print(f"{title}:")
        print("| scenario | robots | API env-steps/s | API agent-steps/s | raw env-steps/s | raw agent-steps/s |")
        print("|---|---:|---:|---:|---:|---:|")
        for r in rows:
            print(
                f"| {r['scenario']} | {r['robots']} | {r['api_env_steps_per_s' + suffix]:,.0f} "
                f"| {r['api_agent_steps_per_s' + suffix]:,.0f} | {r['raw_env_steps_per_s' + suffix]:,.0f} "
                f"| {r['raw_agent_steps_per_s' + suffix]:,.0f} |"
            )
        print()
    print()
    print("| scenario (no swaps) | cells | robots | raw step (us) |")
    print("|---|---:|---:|---:|")
    for r in scaling:
        print(f"| {r['scenario']} | {r['cells']:,} | {r['robots']:,} | {r['raw_us_per_step']:,.1f} |")
    print(f"\nwritten to {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
