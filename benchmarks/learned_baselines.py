"""The learned baselines across their training seeds, beside the extended CA rules: on every grid
suite of protocol 3 and the Webots lattice on the grid, and the transfer to bodies.

Policies: ``ca_rules``, every shipped seed of each learned baseline (``ppo``, ``maskable_ppo``,
``imitation``, ``imitation_gru``: ``training/shipped.py``) and, with ``--runs``, run folders of
``baselines/train_ppo.py`` (their final ``checkpoint.zip``; ablations), on the grid only unless
``--physics``.

Episodes: the protocol's suites, plus ``webots_grid`` (``webots_rect``, ``webots_circle``,
``webots_dynamic``, seeds 0-9, on the grid: the ``webots`` suite's episodes without bodies).
An episode already in the leaderboard's log (``--log``, default the committed
``benchmarks/results/episodes.jsonl``, read only) is taken from it; the others run here and go
to this script's own log (``--episodes``), so a killed run resumes and nothing runs twice.

Writes JSON and prints two Markdown tables: per grid suite, all robots home (share of
episodes, mean over the seeds and each seed's range), refused moves per episode and formation
error, with whether each learned row meets the targets against the CA rules (all home >= CA,
refused moves <= CA + 1, formation error <= 2 x CA); and the transfer table: the physics
suites beside the same episodes on the grid.

    python benchmarks/learned_baselines.py [--runs RUN ...] [--quick] [--workers 2] [--physics]
"""

from __future__ import annotations

import argparse
import json
import sys
from collections import defaultdict
from pathlib import Path
from typing import Any

from cellular_ants_env.evaluation.episode import CHECKPOINT_PREFIX, episode_key, file_hash, policy_factory
from cellular_ants_env.evaluation.log import EpisodeLog, pack, record_key, stale
from cellular_ants_env.evaluation.protocol import Suite, suites
from cellular_ants_env.evaluation.runner import evaluate
from cellular_ants_env.evaluation.stats import aggregate, label
from cellular_ants_env.files import write_text
from cellular_ants_env.training.shipped import LEARNED, member_checkpoint, members

#: The protocol of this benchmark's committed figures (its log, learned_episodes.jsonl).
PROTOCOL_VERSION = "3"
RESULTS = Path(__file__).resolve().parent / "results"
#: Physics suite -> the grid suite whose episodes it repeats on bodies (hard_physics: its maps).
TRANSFER = {"paper_physics": "paper", "webots": "webots_grid", "hard_physics": "hard_grid"}


def all_suites(quick: bool) -> list[Suite]:
    """Protocol 3's suites, ``webots_grid``, and ``hard_grid`` (``hard_physics``'s maps on the grid)."""
    out = list(suites(quick, PROTOCOL_VERSION))
    webots = next(s for s in out if s.name == "webots")
    hard = next(s for s in out if s.name == "hard_physics")
    out.append(Suite("webots_grid", webots.episodes, "grid"))
    out.append(Suite("hard_grid", hard.episodes, "grid"))
    return out


def key(suite: Suite, policy: str, checkpoint: str | None, scenario: str, seed: int) -> tuple[Any, ...]:
    """An episode's key in the logs (``evaluation.log.KEY_FIELDS``). ``hard_grid``'s episodes are
    those of the grid suites of their families, so they are looked up there."""
    name = suite.name
    if name == "hard_grid":
        name = scenario.split("/")[0]
    return episode_key(PROTOCOL_VERSION, policy, checkpoint, name, scenario, seed, suite.backend)


def collect(
    entries: list[tuple[str, str | None, bool]],
    wanted: list[Suite],
    leaderboard: dict[tuple[Any, ...], dict[str, Any]],
    log: EpisodeLog,
    workers: int,
) -> list[dict[str, Any]]:
    """Every (policy, suite) episode's record: from the leaderboard's log, this script's log, or run."""
    out = []
    mine: dict[tuple[Any, ...], dict[str, Any]] | None = None
    for policy, checkpoint, physics in entries:
        for suite in wanted:
            if suite.backend == "physics" and not physics:
                continue
            keys = [key(suite, policy, checkpoint, sc, seed) for sc, seed in suite.episodes]
            todo: dict[str, list[tuple[str, int]]] = defaultdict(list)  # by the suite they are logged in
            for k, pair in zip(keys, suite.episodes, strict=True):
                if k not in leaderboard and k not in log:
                    todo[k[3]].append(pair)
            for logged, pairs in todo.items():
                evaluate(
                    policy,
                    [],
                    episodes=pairs,
                    backend=suite.backend,
                    workers=workers,
                    suite=logged,
                    checkpoint=checkpoint,
                    progress=False,
                    on_record=log.append,
                    protocol=PROTOCOL_VERSION,
                )
            if todo or mine is None:
                mine = {record_key(r): r for r in log.records}
            for k in keys:
                record = dict(leaderboard.get(k) or mine[k])
                record["suite"] = suite.name
                out.append(record)
    return out


#: How the docs' tables name the rows of ``learned_baselines.json`` (in this order) and its suites.
ROW_NAMES = {
    "ca_rules": "CA rules",
    "ppo": "PPO",
    "maskable_ppo": "MaskablePPO",
    "imitation": "Imitation of pibt (MLP)",
    "imitation_gru": "Imitation of pibt (GRU)",
    "mappo": "MAPPO (critic on the global state)",
    "ablation_formation015_seed0": "MaskablePPO, formation 0.15 (seed 0)",
}
SUITE_NAMES = {
    "large": "large (not trained on)",
    "teams": "teams (not trained on)",
    "webots_grid": "Webots lattice, on the grid",
}
GRID_SUITES = (
    "paper",
    "rects",
    "ellipses",
    "mixed",
    "moving",
    "traps",
    "corridors",
    "mazes",
    "dense",
    "large",
    "teams",
)


def met(row: dict[str, Any], ca: dict[str, Any]) -> str:
    """Which of the three targets a learned row meets against the CA rules on the same suite."""
    marks = [
        row["success"]["value"] >= ca["success"]["value"],
        row["collisions"]["value"] <= ca["collisions"]["value"] + 1,
        row["formation_error"]["value"] <= 2 * ca["formation_error"]["value"],
    ]
    return "".join("y" if m else "n" for m in marks)


def grid_table(results: dict[str, Any]) -> str:
    """All home (mean over seeds [lowest-highest seed]) / refused moves / formation error on the
    grid suites, and the targets met against the CA rules, for the CA rules and every learned row
    (the docs make theirs from ``learned_baselines.json`` with this)."""
    rows = results["rows"]
    order = [*(n for n in ROW_NAMES if n in rows), *(n for n in rows if n not in ROW_NAMES)]
    shown = [n for n in order if not n.startswith("ablation")]  # the ablations: in the transfer table
    head = {n: f"{ROW_NAMES.get(n, n)}, 3 seeds" for n in shown} | {"ca_rules": "CA rules (extended)"}
    lines = ["| suite | " + " | ".join(head[n] for n in shown) + " |", "|---|" + "---|" * len(shown)]
    for suite in (*GRID_SUITES, "webots_grid"):
        cells = []
        for name in shown:
            found = rows[name].get(suite)
            if found is None:
                cells.append("-")
                continue
            span = f" [{min(found['by_seed']):.2f}-{max(found['by_seed']):.2f}]" if found["seeds"] > 1 else ""
            mark = "" if name == "ca_rules" else f" ({met(found, rows['ca_rules'][suite])})"
            cells.append(
                f"{found['success']['value']:.2f}{span} / {found['collisions']['value']:.1f} / "
                f"{found['formation_error']['value']:.2f}{mark}"
            )
        lines.append(f"| {SUITE_NAMES.get(suite, suite)} | " + " | ".join(cells) + " |")
    return "\n".join(lines)


def transfer_table(results: dict[str, Any]) -> str:
    """Each physics suite beside the same maps on the grid: all home and refused moves (grid) /
    contacts (bodies), every row of ``learned_baselines.json``."""
    rows = results["rows"]
    lines = [
        "| suite (episodes per seed) | policy | all home, grid | all home, bodies | refused moves, grid "
        "| contacts per episode, bodies |",
        "|---|---|---:|---:|---:|---:|",
    ]
    for physics, on_grid in TRANSFER.items():
        for name in [*(n for n in ROW_NAMES if n in rows), *(n for n in rows if n not in ROW_NAMES)]:
            body, flat = rows[name].get(physics), rows[name].get(on_grid)
            if body is None or flat is None:
                continue
            lines.append(
                f"| {physics} ({body['episodes'] // body['seeds']}) | {ROW_NAMES.get(name, name)} "
                f"| {flat['success']['value']:.2f} "
                f"| {body['success']['value']:.2f} | {flat['collisions']['value']:.1f} "
                f"| {body['collisions']['value']:.1f} |"
            )
    return "\n".join(lines)


def tables(results: dict[str, Any]) -> str:
    """Both tables of a ``learned_baselines.json`` (the docs make theirs from it with this)."""
    return (
        "Grid: all robots home (mean over seeds [lowest-highest seed]) / refused moves per episode / "
        "formation error; targets met against the CA rules (home, refused, formation: y/n)\n"
        + grid_table(results)
        + "\n\nTransfer to bodies: all robots home, grid -> bodies, and refused moves (grid) / contacts (bodies)\n"
        + transfer_table(results)
    )


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--runs", nargs="*", type=Path, default=[], help="run folders of baselines/train_ppo.py")
    parser.add_argument("--quick", action="store_true", help="the quick suites")
    parser.add_argument("--physics", action="store_true", help="the --runs on the physics suites too")
    parser.add_argument("--no-shipped", action="store_true", help="leave out the shipped learned baselines")
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--log", type=Path, default=RESULTS / "episodes.jsonl", help="the leaderboard's log (read)")
    parser.add_argument("--episodes", type=Path, default=RESULTS / "learned_episodes.jsonl", help="this script's log")
    parser.add_argument("--out", type=Path, default=RESULTS / "learned_baselines.json")
    args = parser.parse_args(argv)
    for folder in args.runs:
        if not (folder / "checkpoint.zip").is_file():
            parser.error(f"--runs: {folder} has no checkpoint.zip (a run folder of baselines/train_ppo.py)")
    entries: list[tuple[str, str | None, bool]] = [("ca_rules", None, True)]
    names = {"ca_rules": "ca_rules"}
    for name in () if args.no_shipped else LEARNED:
        for member in members(name):
            entries.append((member, file_hash(member_checkpoint(member)), True))
        names[name] = name
    for folder in args.runs:
        spec = f"{CHECKPOINT_PREFIX}{folder / 'checkpoint.zip'}"
        policy_factory(spec)  # loads it safely and checks it fits, before anything runs
        digest = file_hash(folder / "checkpoint.zip")
        entries.append((spec, digest, args.physics))
        names[label({"policy": spec, "checkpoint": digest})] = folder.name
    leaderboard: dict[tuple[Any, ...], dict[str, Any]] = {}
    if args.log.is_file():
        with EpisodeLog(args.log) as board:
            leaderboard = {record_key(r): r for r in board.records}
    wanted = all_suites(args.quick)
    with EpisodeLog(args.episodes) as log:  # unpacks the committed learned_episodes.jsonl.xz first
        records = collect(entries, wanted, leaderboard, log, args.workers)
        if stale(log.path):  # appended to: refresh the packed copy
            pack(log.path)
    rows = {(names[r["policy"]], r["suite"]): r for r in aggregate(records)}
    results: dict[str, Any] = {"quick": args.quick, "protocol": PROTOCOL_VERSION, "rows": {}}
    for (name, suite), row in rows.items():
        results["rows"].setdefault(name, {})[suite] = {
            "episodes": row["episodes"],
            "seeds": row["seeds"],
            "by_seed": row["by_seed"],
            **{
                m: {"value": e.value, "low": e.low, "high": e.high}
                for m in ("success", "clean", "collisions", "formation_error", "makespan_ratio")
                for e in [row[m]["mean"]]
            },
        }
    write_text(args.out, json.dumps(results, indent=2))
    print(tables(results))
    print(f"\nwritten to {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
