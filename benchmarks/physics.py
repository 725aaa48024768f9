"""The physics backend: acceptance runs of the CA rules and speed.

Part 1, acceptance: the CA-rule policy on ``webots_rect``, ``webots_circle`` and
``webots_dynamic`` (10 seeds each), and on the paper's three 2-D presets (5 seeds each) run on
bodies: every robot home, pymunk contacts robot-obstacle and robot-robot, makespan and
simulated time, each subgroup back in line before it arrives and arriving together, path
efficiency from the bodies' trajectories, the sensor error rates. Then the procedural families'
first ``--maps`` held-out maps (20) of the four families on the paper's grid, on bodies, next to
the same maps on the grid (the harder families on bodies are the leaderboard's ``hard_physics``
suite).

Part 2, speed: real-time factor (simulated seconds per wall-clock second) and CA steps/s for
10, 100 and 1,000 e-pucks driven by the CA policy, medians of ``--repeats`` runs (5), with the
wall time split into physics (drive controller and substeps), sensors (IR rays, kernel,
ground sensors) and the rest (observations, rewards, policy, API); the ground truth of the
sensor error rate (a swept-body query per Moore direction) is timed apart and switched off
for the real-time factor.

Writes ``benchmarks/results/physics_acceptance.{json,md}`` and ``physics_speed.json``, prints
the tables.

    python benchmarks/physics.py            # 10 seeds per Webots scenario, 3 repeats
    python benchmarks/physics.py --quick    # 2 seeds, 1 repeat, shorter speed runs
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import sys
import time
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path
from typing import Any

import cellular_ants_env as ca
from cellular_ants_env.config import DRIVES
from cellular_ants_env.files import write_text
from cellular_ants_env.policies import CARulePolicy
from cellular_ants_env.rollout import rollout
from cellular_ants_env.scenarios import FAMILIES
from cellular_ants_env.scenarios.procedural import PAPER_FAMILIES
from cellular_ants_env.speed import machine

sys.path.insert(0, str(Path(__file__).resolve().parent))
from paper_reproduction import summarise

RESULTS = Path(__file__).resolve().parent / "results"
WEBOTS = ("webots_rect", "webots_circle", "webots_dynamic")
PAPER = ("paper_rect", "paper_ellipse", "paper_dynamic")
#: (label, scenario, robots): the speed runs
SPEED_RUNS = (
    ("10 e-pucks", "webots_rect", 10),
    ("100 e-pucks", "open_64x64_r100", 100),
    ("1,000 e-pucks", "open_256x256_r1000", 1000),
)


def run_one(job: tuple[str, int]) -> dict[str, Any]:
    scenario, seed = job
    env = ca.parallel_env(scenario, backend="physics")
    out = summarise(rollout(env, CARulePolicy(env, seed=seed), seed))
    return out


def acceptance_table(rows: list[dict[str, Any]], names: tuple[str, ...]) -> str:
    lines = [
        "| scenario | seeds | cell | all home | robot-obstacle contacts | robot-robot contacts | makespan (steps) "
        "| simulated s (mean) | in line before arrival (g0, g1) | arrive together (g0, g1) | path efficiency "
        "| IR / ground sensor error |",
        "|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|",
    ]
    for name in names:
        eps = [r for r in rows if r["scenario"] == name]
        if not eps:
            continue
        n = len(eps)
        m = [e["metrics"] for e in eps]
        home = sum(x["success"] for x in m)
        makespans = [x["makespan"] for x in m]
        regained = [sum(e["groups"][g]["regained"] for e in eps) for g in (0, 1)]
        together = [sum(e["groups"][g]["arrived_together"] for e in eps) for g in (0, 1)]
        lines.append(
            f"| {name} | {n} | {m[0]['cell_mm']:.0f} mm | {home}/{n} | {sum(x['obstacle_contacts'] for x in m)} "
            f"| {sum(x['robot_contacts'] for x in m)} | {min(makespans)}-{max(makespans)} "
            f"| {statistics.mean(x['sim_seconds'] for x in m):.0f} | {regained[0]}/{n}, {regained[1]}/{n} "
            f"| {together[0]}/{n}, {together[1]}/{n} | {statistics.mean(x['path_efficiency'] for x in m):.3f} "
            f"| {statistics.mean(x['ir_error_rate'] for x in m):.2%} / "
            f"{statistics.mean(x['ground_error_rate'] for x in m):.2%} |"
        )
    return "\n".join(lines) + "\n"


def run_drive(job: tuple[str, int, str]) -> dict[str, Any]:
    """One CA-rule episode on bodies with ``drive`` (``PhysicsOptions.drive``)."""
    scenario, seed, drive = job
    env = ca.parallel_env(scenario, backend="physics", drive=drive)
    record = rollout(env, CARulePolicy(env, seed=seed), seed)
    return {"scenario": scenario, "seed": seed, "drive": drive, "metrics": record.metrics}


def drive_table(rows: list[dict[str, Any]]) -> str:
    """The two drives side by side on the same episodes (the docs make theirs from
    ``physics_drive.json`` with this): all home, contacts, makespan, path length, and how many
    episodes end exactly as with the dynamic drive."""
    lines = [
        "| scenario | drive | episodes | all home | robot-obstacle contacts | robot-robot contacts | makespan (steps) "
        "| path length (cells, mean) | same end as dynamic |",
        "|---|---|---:|---:|---:|---:|---:|---:|---:|",
    ]
    dynamic = {(r["scenario"], r["seed"]): r["metrics"] for r in rows if r["drive"] == "dynamic"}
    for name in dict.fromkeys(r["scenario"] for r in rows):
        for drive in DRIVES:
            eps = [r for r in rows if r["scenario"] == name and r["drive"] == drive]
            if not eps:
                continue
            m = [e["metrics"] for e in eps]
            spans = [x["makespan"] for x in m]
            same = sum(
                all(e["metrics"][k] == dynamic[(name, e["seed"])][k] for k in ("success", "makespan", "steps"))
                for e in eps
            )
            lines.append(
                f"| {name} | {drive} | {len(m)} | {sum(x['success'] for x in m)}/{len(m)} "
                f"| {sum(x['obstacle_contacts'] for x in m)} | {sum(x['robot_contacts'] for x in m)} "
                f"| {min(spans)}-{max(spans)} | {statistics.mean(x['path_length'] for x in m):.1f} "
                f"| {same}/{len(m)} |"
            )
    return "\n".join(lines) + "\n"


def drive_tables(result: dict[str, Any]) -> str:
    """The tables of ``physics_drive.json``: the episodes, then the speed (the same run)."""
    return drive_table(result["episodes"]) + "\n" + speed_table(result["speed"])


def run_family(job: tuple[str, str]) -> dict[str, Any]:
    scenario, backend = job
    env = ca.parallel_env(scenario, backend=backend)
    record = rollout(env, CARulePolicy(env, seed=0), 0)
    return {"scenario": scenario, "backend": backend, "metrics": record.metrics}


def family_table(rows: list[dict[str, Any]]) -> str:
    lines = [
        "| family | maps | backend | all home | success, no contact / collision | robot-obstacle contacts "
        "| robot-robot contacts | makespan / lower bound (median) | failed maps |",
        "|---|---:|---|---:|---:|---:|---:|---:|---|",
    ]
    for family in PAPER_FAMILIES:
        for backend in ("grid", "physics"):
            eps = [r for r in rows if r["backend"] == backend and r["scenario"].startswith(family + "/")]
            if not eps:
                continue
            m = [e["metrics"] for e in eps]
            clean = sum(x["success"] and x["collisions"] == 0 for x in m)
            ratio = statistics.median(x["makespan"] / max(x["makespan_lower_bound"], 1) for x in m)
            failed = [e["scenario"].split("/")[1] for e in eps if not e["metrics"]["success"]]
            lines.append(
                f"| {family} | {len(m)} | {backend} | {sum(x['success'] for x in m)}/{len(m)} | {clean}/{len(m)} "
                f"| {sum(x.get('obstacle_contacts', 0) for x in m)} | {sum(x.get('robot_contacts', 0) for x in m)} "
                f"| {ratio:.2f} | {', '.join(failed) or '-'} |"
            )
    return "\n".join(lines) + "\n"


def speed_run(scenario: str, steps: int, truth: bool, drive: str = "dynamic") -> dict[str, float]:
    """One timed run of ``steps`` CA steps (the episode ends earlier if every robot is home)."""
    env = ca.parallel_env(scenario, backend="physics", max_cycles=steps, sensor_truth=truth, drive=drive)
    policy = CARulePolicy(env, seed=0)
    observations, _ = env.reset(seed=0)
    sim: Any = env.simulation
    for key in sim.seconds:
        sim.seconds[key] = 0.0
    done = 0
    started = time.perf_counter()
    while env.agents:
        observations, *_ = env.step(policy.act({a: observations[a] for a in env.agents}))
        done += 1
    wall = time.perf_counter() - started
    simulated = done * sim.step_seconds
    return {
        "steps": done,
        "wall_s": wall,
        "sim_s": simulated,
        "rtf": simulated / wall,
        "ca_steps_per_s": done / wall,
        "physics_s": sim.seconds["physics"],
        "sensors_s": sim.seconds["sensors"],
        "truth_s": sim.seconds["truth"],
        "rest_s": wall - sum(sim.seconds.values()),
    }


def speed(repeats: int, quick: bool) -> list[dict[str, Any]]:
    rows = []
    for label, scenario, robots in SPEED_RUNS:
        steps = {10: 120, 100: 40, 1000: 20}[robots] // (2 if quick else 1)
        for drive, truth in (("dynamic", False), ("dynamic", True), ("kinematic", False)):
            runs: list[dict[str, float]] = []
            for _ in range(repeats):
                runs.append(speed_run(scenario, steps, truth, drive))
            median = {k: statistics.median(r[k] for r in runs) for k in runs[0]}
            rows.append(
                {
                    "label": label,
                    "scenario": scenario,
                    "robots": robots,
                    "sensor_truth": truth,
                    "drive": drive,
                    **median,
                }
            )
    return rows


def speed_table(rows: list[dict[str, Any]]) -> str:
    lines = [
        "| e-pucks | scenario | drive | truth | real-time factor | CA steps/s | physics s / sim s | sensors s / sim s "
        "| truth s / sim s | rest s / sim s |",
        "|---|---|---|---|---:|---:|---:|---:|---:|---:|",
    ]
    for r in rows:
        per = r["sim_s"]
        lines.append(
            f"| {r['robots']:,} | {r['scenario']} | {r.get('drive', 'dynamic')} "
            f"| {'on' if r['sensor_truth'] else 'off'} | {r['rtf']:.1f} "
            f"| {r['ca_steps_per_s']:.1f} | {r['physics_s'] / per:.4f} | {r['sensors_s'] / per:.4f} "
            f"| {r['truth_s'] / per:.4f} | {r['rest_s'] / per:.4f} |"
        )
    return "\n".join(lines) + "\n"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--quick", action="store_true", help="2 seeds per scenario, 1 repeat")
    parser.add_argument("--workers", type=int, default=min(2, os.cpu_count() or 1))
    parser.add_argument("--maps", type=int, default=None, help="held-out maps per family (default 20, quick 3)")
    parser.add_argument("--repeats", type=int, default=None, help="speed repeats (default 5, quick 1)")
    parser.add_argument("--skip-speed", action="store_true", help="acceptance runs only")
    parser.add_argument("--skip-acceptance", action="store_true", help="speed runs only")
    parser.add_argument(
        "--drives",
        action="store_true",
        help="only the drives compared: the acceptance episodes and the speed runs with both (physics_drive.json)",
    )
    args = parser.parse_args()
    webots_seeds, paper_seeds = (2, 1) if args.quick else (10, 5)
    jobs = [(n, s) for n in WEBOTS for s in range(webots_seeds)] + [(n, s) for n in PAPER for s in range(paper_seeds)]
    RESULTS.mkdir(parents=True, exist_ok=True)
    if args.drives:  # the two drives on the same episodes, and their speed in the same run
        with ProcessPoolExecutor(max_workers=args.workers) as pool:
            drive_rows = list(pool.map(run_drive, [(n, s, d) for n, s in jobs for d in DRIVES]))
        result = {
            "date": time.strftime("%Y-%m-%d %H:%M:%S"),
            "machine": machine(),  # the load among its entries
            "episodes": drive_rows,
            "speed": speed(args.repeats or (1 if args.quick else 5), args.quick),
        }
        write_text(RESULTS / "physics_drive.json", json.dumps(result, indent=1) + "\n")
        print(drive_tables(result))
        return
    if not args.skip_acceptance:
        with ProcessPoolExecutor(max_workers=args.workers) as pool:
            rows = list(pool.map(run_one, jobs))
        maps = args.maps or (3 if args.quick else 20)
        family_jobs = [
            (f"{name}/{seed}", backend)
            for name in PAPER_FAMILIES  # the harder families on bodies: the leaderboard's hard_physics suite
            for seed in FAMILIES[name].heldout_seeds[:maps]
            for backend in ("grid", "physics")
        ]
        with ProcessPoolExecutor(max_workers=args.workers) as pool:
            family_rows = list(pool.map(run_family, family_jobs))
        table = acceptance_table(rows, WEBOTS + PAPER) + "\n" + family_table(family_rows)
        write_text(RESULTS / "physics_acceptance.json", json.dumps(rows + family_rows, indent=1) + "\n")
        write_text(RESULTS / "physics_acceptance.md", table)
        print(table)
    if not args.skip_speed:
        repeats = args.repeats or (1 if args.quick else 5)
        rows_speed = speed(repeats, args.quick)
        write_text(RESULTS / "physics_speed.json", json.dumps(rows_speed, indent=1) + "\n")
        print(speed_table(rows_speed))


if __name__ == "__main__":
    main()
