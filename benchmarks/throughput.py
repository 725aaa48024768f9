"""Throughput of the grid backend: env-steps/s and agent-steps/s with random actions.

Measures each scenario through the PettingZoo ``ParallelEnv`` API (dicts in and out, resets
included when an episode ends) and through the raw simulation (integer arrays), then the
raw step cost as the grid grows at a fixed robot count and as the robot count grows on a
fixed grid. Scenarios come from the registry. With the compiled kernel (the default when
numba is installed) it also times the numpy path on the two target cases, POGEMA's PettingZoo
wrapper in the same run (``benchmarks/pogema_peer.py``, in its own virtualenv), and the
kernel's first-call compile time in a new process with an empty and with a warm cache.
Medians over repeats; writes JSON to ``benchmarks/results/throughput.json`` and prints
Markdown tables.

    python benchmarks/throughput.py            # full run (about 6 minutes)
    python benchmarks/throughput.py --quick    # under a minute
    python benchmarks/throughput.py --no-peer  # without POGEMA
"""

from __future__ import annotations

import argparse
import functools
import json
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

import pogema_peer

import cellular_ants_env as ca
from cellular_ants_env.core import jit
from cellular_ants_env.files import write_text
from cellular_ants_env.speed import (
    api_seconds_per_step,
    describe_machine,
    floor_seconds_per_step,
    machine,
    raw_seconds_per_step,
    user_loop_seconds_per_step,
)

API_CASES = ("paper_rect", "open_70x70_r10", "open_256x256_r100", "open_256x256_r1000")
AREA_CASES = ("open_32x32_r100", "open_64x64_r100", "open_128x128_r100", "open_256x256_r100", "open_512x512_r100")
ROBOT_CASES = ("open_256x256_r10", "open_256x256_r100", "open_256x256_r1000", "open_256x256_r10000")
RESULTS = Path(__file__).resolve().parent / "results" / "throughput.json"


#: our case -> POGEMA's comparable case (benchmarks/pogema_peer.py) for the targets
PEER_CASES = {"paper_rect": "paper_size", "open_256x256_r1000": "open_256x256_r1000"}
time_api, time_raw = api_seconds_per_step, raw_seconds_per_step
# a new process: import, one env, its first step (the kernel's compile or cache load)
_FIRST_STEP = (
    "import time; t = time.perf_counter(); import cellular_ants_env as ca; "
    "env = ca.parallel_env('paper_rect'); env.reset(seed=0); env.step({a: 0 for a in env.agents}); "
    "print(time.perf_counter() - t)"
)


def median_time(fn: Any, scenario: str, steps: int, repeats: int, swaps: bool = True, kernels: str = "auto") -> float:
    fn(scenario, max(10, steps // 10), 0, swaps, kernels)  # warm-up
    return statistics.median(fn(scenario, steps, r, swaps, kernels) for r in range(repeats))


def first_step_seconds() -> dict[str, float]:
    """Seconds from a new process's start of import to the end of its first env step, with an
    empty kernel cache (the compile) and again with the cache it left (warm), and with
    ``kernels="numpy"`` for comparison."""
    out = {}
    with tempfile.TemporaryDirectory() as cache:
        env = {**os.environ, "NUMBA_CACHE_DIR": cache}
        for label in ("empty_cache", "warm_cache"):
            done = subprocess.run([sys.executable, "-c", _FIRST_STEP], capture_output=True, text=True, env=env)
            out[label] = float(done.stdout.strip())
    numpy_only = _FIRST_STEP.replace("'paper_rect')", "'paper_rect', kernels='numpy')")
    done = subprocess.run([sys.executable, "-c", numpy_only], capture_output=True, text=True, check=True)
    out["numpy_path"] = float(done.stdout.strip())
    return out


def user_loops(quick: bool, rounds: int, venv: Path) -> dict[str, Any]:
    """Ours and POGEMA in a loop as a user writes it (a new action dict from ``rng.integers``
    every step, no resets), alternated ``rounds`` times in this run: median seconds per step."""
    peer_steps = pogema_peer.steps(quick)
    steps = {ours: peer_steps[theirs] for ours, theirs in PEER_CASES.items()}  # the same as POGEMA's
    for ours in PEER_CASES:  # warm-up
        user_loop_seconds_per_step(ours, max(10, steps[ours] // 10), 0)
    mine: dict[str, list[float]] = {ours: [] for ours in PEER_CASES}
    theirs: dict[str, list[float]] = {peer: [] for peer in PEER_CASES.values()}
    for r in range(rounds):
        for ours in PEER_CASES:
            mine[ours].append(user_loop_seconds_per_step(ours, steps[ours], r))
        times = pogema_peer.measure(peer_steps, 1, venv, loop="fresh")
        for peer, ts in times.items():
            theirs[peer] += ts
    return {
        "rounds": rounds,
        "steps": steps,
        "ours_seconds": {k: statistics.median(v) for k, v in mine.items()},
        "pogema_seconds": {k: statistics.median(v) for k, v in theirs.items()},
    }


def steps_for(n_robots: int, budget: int) -> int:
    return max(50, budget // max(n_robots, 100))


def tables(payload: dict[str, Any]) -> str:
    """The tables of a ``throughput.json`` (the docs make theirs from the JSON with this): against
    POGEMA (when it ran), the API and raw step with and without slot swaps, the raw step by size."""
    rows, scaling = payload["throughput"], payload["scaling"]
    peer, numpy_path = payload["pogema"]["env_steps_per_s"], payload["numpy_path_api_env_steps_per_s"]
    line = describe_machine(payload["machine"])
    out: list[str] = [line, ""] if line else []
    if peer:
        out += [
            "against POGEMA's PettingZoo wrapper, same run (env-steps/s, slot swaps on):",
            "| our scenario | robots | ours | ours, numpy path | POGEMA case | POGEMA | ratio | ratio, numpy path |",
            "|---|---:|---:|---:|---|---:|---:|---:|",
        ]
        for ours, theirs in PEER_CASES.items():
            r = next(row for row in rows if row["scenario"] == ours)
            mine, slow = r["api_env_steps_per_s"], numpy_path.get(ours, float("nan"))
            out.append(
                f"| {ours} | {r['robots']:,} | {mine:,.0f} | {slow:,.0f} | {theirs} | {peer[theirs]:,.0f} "
                f"| {mine / peer[theirs]:.1f}x | {slow / peer[theirs]:.1f}x |"
            )
        out.append("")
    if all("floor_env_steps_per_s" in r for r in rows):
        out += [
            'infos="in_place" (one info dict per robot, updated) and the floor of the dict layer (the five dicts '
            "and the actions' check, no simulation; `speed.floor_seconds_per_step`), slot swaps on, API env-steps/s:",
            '| scenario | robots | infos="fresh" (default) | infos="in_place" | in place / fresh | floor '
            "| floor / fresh |",
            "|---|---:|---:|---:|---:|---:|---:|",
        ]
        for r in rows:
            fresh, n = r["api_env_steps_per_s"], r["robots"]
            shared, floor = r["api_agent_steps_per_s_in_place"] / n, r["floor_env_steps_per_s"]
            out.append(
                f"| {r['scenario']} | {n:,} | {fresh:,.0f} | {shared:,.0f} | {shared / fresh:.2f}x | {floor:,.0f} "
                f"| {floor / fresh:.2f}x |"
            )
        out.append("")
    loops = payload.get("user_loop") or {}
    if loops:
        out += [
            f"a loop as a user writes it (a new action dict from `rng.integers` every step, no resets), "
            f"alternated with POGEMA {loops['rounds']} times in the same run, medians (env-steps/s):",
            "| our scenario | robots | ours | POGEMA case | POGEMA | ratio |",
            "|---|---:|---:|---|---:|---:|",
        ]
        for ours, theirs in PEER_CASES.items():
            mine, peer_rate = 1 / loops["ours_seconds"][ours], 1 / loops["pogema_seconds"][theirs]
            robots = ca.get_scenario(ours).n_robots
            out.append(f"| {ours} | {robots:,} | {mine:,.0f} | {theirs} | {peer_rate:,.0f} | {mine / peer_rate:.1f}x |")
        out.append("")
    for suffix, title in (("", "default (slot swaps on)"), ("_no_swaps", "slot_swaps=False")):
        out += [
            f"{title}, {payload['kernels']}:",
            "| scenario | robots | API env-steps/s | API agent-steps/s | raw env-steps/s | raw agent-steps/s |",
            "|---|---:|---:|---:|---:|---:|",
        ]
        for r in rows:
            out.append(
                f"| {r['scenario']} | {r['robots']} | {r['api_env_steps_per_s' + suffix]:,.0f} "
                f"| {r['api_agent_steps_per_s' + suffix]:,.0f} | {r['raw_env_steps_per_s' + suffix]:,.0f} "
                f"| {r['raw_agent_steps_per_s' + suffix]:,.0f} |"
            )
        out.append("")
    out += ["| scenario (no swaps) | cells | robots | raw step (us) |", "|---|---:|---:|---:|"]
    out += [f"| {r['scenario']} | {r['cells']:,} | {r['robots']:,} | {r['raw_us_per_step']:,.1f} |" for r in scaling]
    first = payload.get("first_step_seconds") or {}
    if first:
        out.append(
            f"\nnew process, import to first step done: {first['empty_cache']:.2f} s with an empty kernel cache, "
            f"{first['warm_cache']:.2f} s warm, {first['numpy_path']:.2f} s on the numpy path"
        )
    return "\n".join(out)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--quick", action="store_true", help="short run (a few seconds)")
    parser.add_argument("--repeats", type=int, default=None, help="repeats per measurement (median)")
    parser.add_argument("--out", type=Path, default=RESULTS, help=f"JSON output (default {RESULTS})")
    parser.add_argument("--no-peer", action="store_true", help="do not time POGEMA")
    parser.add_argument("--pogema-venv", type=Path, default=pogema_peer.DEFAULT_VENV, help="POGEMA's virtualenv")
    args = parser.parse_args(argv)
    repeats = args.repeats or (3 if args.quick else 7)
    budget = 200_000 if args.quick else 2_000_000  # agent-steps per measurement

    rows = []
    for name in API_CASES:
        n = ca.get_scenario(name).n_robots
        steps = steps_for(n, budget)
        row: dict[str, Any] = {"scenario": name, "robots": n, "steps": steps}
        in_place = median_time(functools.partial(time_api, infos="in_place"), name, steps, repeats)
        row["api_agent_steps_per_s_in_place"] = n / in_place
        floor_seconds_per_step(name, max(10, steps // 10), 0)  # warm-up
        floor = statistics.median(floor_seconds_per_step(name, steps, r) for r in range(repeats))
        row["floor_env_steps_per_s"] = 1 / floor
        for swaps, suffix in ((True, ""), (False, "_no_swaps")):
            api = median_time(time_api, name, steps, repeats, swaps)
            raw = median_time(time_raw, name, steps, repeats, swaps)
            row[f"api_env_steps_per_s{suffix}"] = 1 / api
            row[f"api_agent_steps_per_s{suffix}"] = n / api
            row[f"raw_env_steps_per_s{suffix}"] = 1 / raw
            row[f"raw_agent_steps_per_s{suffix}"] = n / raw
        rows.append(row)
    numpy_path = {}  # the numpy path on the target cases (A/B against the kernel)
    if jit.AVAILABLE:
        for name in PEER_CASES:
            steps = steps_for(ca.get_scenario(name).n_robots, budget // 4)
            numpy_path[name] = 1 / median_time(time_api, name, steps, repeats, True, "numpy")
    peer: dict[str, Any] = {}
    if not args.no_peer:
        times = pogema_peer.measure(pogema_peer.steps(args.quick), repeats, args.pogema_venv)
        peer = {case: 1 / statistics.median(ts) for case, ts in times.items()}  # env-steps/s
    loops = {} if args.no_peer else user_loops(args.quick, 3, args.pogema_venv)
    scaling = []
    for name in dict.fromkeys(AREA_CASES + ROBOT_CASES):
        s = ca.get_scenario(name)
        raw = median_time(time_raw, name, steps_for(s.n_robots, budget // 4), repeats, swaps=False)
        scaling.append(
            {"scenario": name, "cells": s.height * s.width, "robots": s.n_robots, "raw_us_per_step": raw * 1e6}
        )

    first = first_step_seconds() if jit.AVAILABLE else {}
    payload = {
        "machine": machine(),
        "date": time.strftime("%Y-%m-%d %H:%M:%S"),
        "repeats": repeats,
        "kernels": "numba" if jit.AVAILABLE else "numpy",
        "throughput": rows,
        "numpy_path_api_env_steps_per_s": numpy_path,
        "pogema": {"version": pogema_peer.POGEMA, "cases": pogema_peer.CASES, "env_steps_per_s": peer},
        "user_loop": loops,
        "scaling": scaling,
        "first_step_seconds": first,
    }
    write_text(args.out, json.dumps(payload, indent=2))
    print(tables(payload))
    print(f"\nwritten to {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
