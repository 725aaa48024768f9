"""Reproduce the paper's 2-D CA experiments with the CA-rule policy, then go past them.

Part 1, the paper: ``paper_rect``, ``paper_ellipse`` and ``paper_dynamic`` with the paper's
parameters, 20 seeds each (the seed drives the policy's ACO sampling and the env's reset), under
each *variant* of ``VARIANTS``: the chapter's rules alone (``rules="paper"``), the extended rules
(the default), the extended rules without the final-approach rule (the ablation behind "back in
line before arrival"), the extended rules with the trail evaporated before the second subgroup
starts (``evaporation_period=2``: a trail lasts 20 steps, the release comes after 25; the control
behind "fewer communications"), and both rule sets with ``corner_cutting=False``. For every
episode: do all robots reach their nests within the 100 steps, with no collision? Is each
subgroup's formation back in line before it arrives, and does it arrive together? Does the second
subgroup follow the first one's trail (share of its moves onto pheromone) and make fewer
communications (formation-control decisions)?

Part 2, past the paper: every procedural family of protocols 1-3 (``REPRODUCED``; the kinds of
protocol 4 are measured by the leaderboard) on its first ``--maps`` held-out seeds, with the
paper's rules, the extended rules, and the extended rules without corner cutting: success (every
robot home, no collision), makespan over the lower bound, collisions, communications per
subgroup; the failed maps are listed and one failure of the extended rules per family is drawn
(``failure_<family>.png``), as is the first held-out map of each family (``family_<family>.png``).

Writes ``benchmarks/results/paper_reproduction.{json,md}``, ``heldout.{json,md}`` and the
pictures; prints the Markdown tables.

    python benchmarks/paper_reproduction.py                 # 20 seeds, 100 maps per family
    python benchmarks/paper_reproduction.py --quick         # 3 seeds, 10 maps
"""

from __future__ import annotations

import argparse
import hashlib
import json
import lzma
import os
import statistics
import sys
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path
from typing import Any

import cellular_ants_env as ca
from cellular_ants_env.evaluation.log import record_hash
from cellular_ants_env.evaluation.stats import wilson
from cellular_ants_env.files import write_bytes, write_text
from cellular_ants_env.policies import CARulePolicy
from cellular_ants_env.render.png import save_png
from cellular_ants_env.rollout import EpisodeRecord, rollout
from cellular_ants_env.scenarios import FAMILIES
from cellular_ants_env.scenarios.procedural import HARD_FAMILIES, PAPER_FAMILIES

#: The families of part 2 (the tables stay those of protocols 1-3 as families are added).
REPRODUCED = (*PAPER_FAMILIES, *HARD_FAMILIES)

RESULTS = Path(__file__).resolve().parent / "results"
PAPER_SCENARIOS = ("paper_rect", "paper_ellipse", "paper_dynamic")


#: name -> (policy arguments, env arguments).
VARIANTS: dict[str, tuple[dict[str, Any], dict[str, Any]]] = {
    "paper rules": ({"rules": "paper"}, {}),
    "extended rules": ({}, {}),
    "extended, no final approach": ({"without": ("final_approach",)}, {}),
    "extended, trail gone before g1": ({}, {"evaporation_period": 2}),
    "paper rules, no corner cutting": ({"rules": "paper"}, {"corner_cutting": False}),
    "extended, no corner cutting": ({}, {"corner_cutting": False}),
}
#: The variants of part 2.
HELDOUT_VARIANTS = ("paper rules", "extended rules", "extended, no corner cutting")


def run_one(job: tuple[str, str, int]) -> dict[str, Any]:
    variant, scenario, seed = job
    policy_kw, env_kw = VARIANTS[variant]
    try:
        env = ca.parallel_env(scenario, **env_kw)
    except ValueError as err:  # e.g. a map that needs a squeeze without corner cutting
        return {"variant": variant, "scenario": scenario, "seed": seed, "refused": str(err)}
    record = rollout(env, CARulePolicy(env, seed=seed, **policy_kw), seed)
    return {"variant": variant, **summarise(record)}


def summarise(record: EpisodeRecord) -> dict[str, Any]:
    out = record.as_dict()
    for g, group in zip(out["groups"], record.groups):
        first = min((a for a in group.arrival_steps if a >= 0), default=-1)
        g["formation_before_arrival"] = group.formation[first - 2] if first >= 2 else None
        g["max_formation_error"] = max(group.formation, default=0.0)
        g["regained"] = first >= 2 and group.formation[first - 2] == 0.0
    return out


def paper_table(rows: list[dict[str, Any]]) -> str:
    lines = [
        "| rules | scenario | seeds | all home in 100 steps | collisions | makespan | in line before arrival "
        "(g0, g1) | arrive together (g0, g1) | communications g0 / g1 (mean) | g1 moves onto pheromone |",
        "|---|---|---:|---:|---:|---:|---:|---:|---:|---:|",
    ]
    for variant in VARIANTS:
        for name in PAPER_SCENARIOS:
            eps = [r for r in rows if r["scenario"] == name and r["variant"] == variant]
            if not eps:
                continue
            n = len(eps)
            home = sum(e["metrics"]["success"] for e in eps)
            collisions = sum(e["metrics"]["collisions"] for e in eps)
            makespans = [e["metrics"]["makespan"] for e in eps]
            regained = [sum(e["groups"][g]["regained"] for e in eps) for g in (0, 1)]
            together = [sum(e["groups"][g]["arrived_together"] for e in eps) for g in (0, 1)]
            comms = [statistics.mean(e["groups"][g]["communications"] for e in eps) for g in (0, 1)]
            fewer = sum(e["groups"][1]["communications"] < e["groups"][0]["communications"] for e in eps)
            trail = statistics.mean(e["groups"][1]["trail_share"] for e in eps)
            apart = max(e["groups"][1]["formation_before_arrival"] or 0.0 for e in eps)
            lines.append(
                f"| {variant} | {name} | {n} | {home}/{n} | {collisions} | {min(makespans)}-{max(makespans)} "
                f"| {regained[0]}/{n}, {regained[1]}/{n}"
                + (f" (g1 up to {apart:.1f} apart)" if apart else "")
                + f" | {together[0]}/{n}, {together[1]}/{n} "
                f"| {comms[0]:.1f} / {comms[1]:.1f} (fewer in {fewer}/{n}) | {trail:.0%} |"
            )
    return "\n".join(lines)


def heldout_table(rows: list[dict[str, Any]]) -> str:
    lines = [
        "| family | rules | maps | success, no collision [95% CI] | all home | success rate (robots) "
        "| collisions (total) | makespan / lower bound (median) | communications g0 / g1 (mean) | failed maps |",
        "|---|---|---:|---:|---:|---:|---:|---:|---:|---|",
    ]
    for family in REPRODUCED:
        for variant in HELDOUT_VARIANTS:
            eps = [r for r in rows if r["scenario"].startswith(family + "/") and r["variant"] == variant]
            if not eps:
                continue
            played = [e for e in eps if "refused" not in e]
            refused = len(eps) - len(played)
            n = len(played)
            clean = [e for e in played if e["metrics"]["success"] and e["metrics"]["collisions"] == 0]
            home = sum(bool(e["metrics"]["success"]) for e in played)
            ratio = statistics.median(e["metrics"]["makespan"] / e["metrics"]["makespan_lower_bound"] for e in played)
            comms = [statistics.mean(e["groups"][g]["communications"] for e in played) for g in (0, 1)]
            failed = [e["scenario"].split("/")[1] for e in played if e not in clean]
            shown = ", ".join(failed[:12]) + (f" and {len(failed) - 12} more" if len(failed) > 12 else "")
            ci = wilson(len(clean), n)
            lines.append(
                f"| {family} | {variant} | {n}"
                + (f" ({refused} refused)" if refused else "")
                + f" | {len(clean)}/{n} ({len(clean) / n:.0%}) [{ci.low:.2f}, {ci.high:.2f}] | {home}/{n} "
                f"| {statistics.mean(e['metrics']['success_rate'] for e in played):.3f} "
                f"| {sum(e['metrics']['collisions'] for e in played)} | {ratio:.2f} "
                f"| {comms[0]:.1f} / {comms[1]:.1f} | {shown or '-'} |"
            )
    return "\n".join(lines)


def picture(scenario: str, seed: int, path: Path, play: bool) -> None:
    """The map ``scenario`` at reset, or at the end of the extended rules' episode (``play``)."""
    env = ca.parallel_env(scenario, render_mode="rgb_array")
    policy = CARulePolicy(env, seed=seed)
    observations, _ = env.reset(seed=seed)
    policy.reset()
    while play and env.agents:
        observations, *_ = env.step(policy.act({a: observations[a] for a in env.agents}))
    frame = env.render()
    assert frame is not None and not isinstance(frame, str)
    save_png(path, frame)


def draw_failures(rows: list[dict[str, Any]], out: Path) -> dict[str, str]:
    """One failed map of the extended rules per family (the fewest robots home), drawn at the end."""
    drawn = {}
    for family in REPRODUCED:
        failed = [
            r
            for r in rows
            if r["variant"] == "extended rules"
            and r["scenario"].startswith(family + "/")
            and not (r["metrics"]["success"] and r["metrics"]["collisions"] == 0)
        ]
        if failed:
            worst = min(failed, key=lambda r: (r["metrics"]["success_rate"], r["scenario"]))
            picture(worst["scenario"], worst["seed"], out / f"failure_{family}.png", play=True)
            drawn[family] = str(worst["scenario"])
    return drawn


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--seeds", type=int, default=20, help="seeds per paper scenario (default 20)")
    parser.add_argument("--maps", type=int, default=100, help="held-out maps per family (default 100)")
    parser.add_argument("--quick", action="store_true", help="3 seeds and 10 maps")
    parser.add_argument("--workers", type=int, default=os.cpu_count() or 1, help="processes")
    parser.add_argument("--out", type=Path, default=RESULTS, help=f"output folder (default {RESULTS})")
    args = parser.parse_args(argv)
    seeds, maps = (3, 10) if args.quick else (args.seeds, args.maps)

    paper_jobs = [(v, name, seed) for v in VARIANTS for name in PAPER_SCENARIOS for seed in range(seeds)]
    heldout_jobs = [
        (v, f"{name}/{seed}", 0)
        for v in HELDOUT_VARIANTS
        for name, fam in ((n, FAMILIES[n]) for n in REPRODUCED)
        for seed in fam.heldout_seeds[:maps]
    ]
    with ProcessPoolExecutor(max_workers=max(1, args.workers)) as pool:
        paper_rows = list(pool.map(run_one, paper_jobs, chunksize=4))
        heldout_rows = list(pool.map(run_one, heldout_jobs, chunksize=8))

    paper_md = paper_table(paper_rows)
    heldout_md = heldout_table(heldout_rows)
    failures = draw_failures(heldout_rows, args.out)
    for family, fam in ((n, FAMILIES[n]) for n in REPRODUCED):
        picture(f"{family}/{fam.heldout_seeds[0]}", 0, args.out / f"family_{family}.png", play=False)
    drawn = "".join(f"\nDrawn failure ({family}): {name}\n" for family, name in failures.items())
    write_text(args.out / "paper_reproduction.json", json.dumps(paper_rows, indent=1))
    write_text(args.out / "paper_reproduction.md", paper_md + "\n")
    # every held-out episode's record, packed (9 MB of JSON as about 0.3 MB): `xz -dk` to read it
    heldout_json = json.dumps(heldout_rows, indent=1).encode()
    write_bytes(args.out / "heldout.json.xz", lzma.compress(heldout_json))
    # its hash, as sha256sum writes it: `xz -dk heldout.json.xz && sha256sum -c heldout.json.sha256`
    record_hash(args.out / "heldout.json", hashlib.sha256(heldout_json).hexdigest())
    write_text(args.out / "heldout.md", heldout_md + "\n" + drawn)
    print(paper_md)
    print()
    print(heldout_md)
    print(drawn)
    return 0


if __name__ == "__main__":
    sys.exit(main())
