"""The learned baselines across training seeds, next to the extended CA rules, on the grid.

For every run folder given (``baselines/train_ppo.py --out``; its ``checkpoint.json`` says the
algorithm), evaluates the final checkpoint on the grid suites of protocol 3 (held-out maps)
and on the Webots lattice on the grid (``webots_rect``, ``webots_circle``, ``webots_dynamic``,
seeds 0-9 each), and ranks each algorithm by the mean over its seeds, with the range across
seeds, beside the extended CA rules on the same episodes. Writes JSON and prints a Markdown
table: all robots home (share of episodes), refused moves per episode and the formation error.

    python benchmarks/learned_baselines.py RUN [RUN ...] [--quick] [--workers 2] [--out FILE]
"""

from __future__ import annotations

import argparse
import json
import statistics
import sys
from pathlib import Path
from typing import Any

from cellular_ants_env.evaluation.protocol import suites
from cellular_ants_env.evaluation.runner import evaluate
from cellular_ants_env.files import write_text

RESULTS = Path(__file__).resolve().parent / "results" / "learned_baselines.json"
WEBOTS_ON_GRID = ("webots_rect", "webots_circle", "webots_dynamic")
METRICS = ("success", "collisions", "formation_error")


def grid_suites(quick: bool) -> dict[str, tuple[tuple[str, int], ...]]:
    """Suite name -> episodes: protocol 3's grid suites and the Webots lattice on the grid."""
    out = {s.name: s.episodes for s in suites(quick) if s.backend == "grid"}
    out["webots_grid"] = tuple((name, seed) for name in WEBOTS_ON_GRID for seed in range(2 if quick else 10))
    return out


def summary(records: list[dict[str, Any]]) -> dict[str, float]:
    """Mean of each metric over the episodes (success as the share of all-home episodes)."""
    return {m: statistics.fmean(float(r["metrics"][m]) for r in records) for m in METRICS}


def run(policy: str, episodes: dict[str, Any], workers: int) -> dict[str, dict[str, float]]:
    """``policy`` (a name or ``checkpoint:PATH``) on every suite of ``episodes``."""
    return {
        name: summary(evaluate(policy, [], episodes=list(eps), workers=workers, suite=name))
        for name, eps in episodes.items()
    }


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("runs", nargs="+", type=Path, help="run folders of baselines/train_ppo.py")
    parser.add_argument("--quick", action="store_true", help="the quick suites")
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--out", type=Path, default=RESULTS)
    args = parser.parse_args(argv)
    episodes = grid_suites(args.quick)
    for folder in args.runs:
        if not (folder / "checkpoint.zip").is_file():
            parser.error(f"{folder}: no checkpoint.zip (a run folder of baselines/train_ppo.py)")
    results: dict[str, Any] = {"ca_rules": {"seeds": {"-": run("ca_rules", episodes, args.workers)}}}
    for folder in args.runs:
        meta = json.loads((folder / "checkpoint.json").read_text())
        algo = meta.get("algorithm", "ppo")
        entry = results.setdefault(algo, {"seeds": {}})
        entry["seeds"][str(meta["seed"])] = {
            "steps": meta["steps"],
            **run(f"checkpoint:{folder / 'checkpoint.zip'}", episodes, args.workers),
        }
    for entry in results.values():
        per_seed = [v for v in entry["seeds"].values()]
        entry["suites"] = {
            name: {
                m: {
                    "mean": statistics.fmean(s[name][m] for s in per_seed),
                    "min": min(s[name][m] for s in per_seed),
                    "max": max(s[name][m] for s in per_seed),
                }
                for m in METRICS
            }
            for name in episodes
        }
    write_text(args.out, json.dumps({"quick": args.quick, "results": results}, indent=2))
    names = list(results)
    print("all robots home / refused moves per episode / formation error; mean over seeds [min-max]")
    print("| suite | " + " | ".join(names) + " |")
    print("|---|" + "---|" * len(names))
    for suite in episodes:
        cells = []
        for algo in names:
            s = results[algo]["suites"][suite]
            seeds = len(results[algo]["seeds"])
            span = f" [{s['success']['min']:.2f}-{s['success']['max']:.2f}]" if seeds > 1 else ""
            cells.append(
                f"{s['success']['mean']:.2f}{span} / {s['collisions']['mean']:.1f} / {s['formation_error']['mean']:.2f}"
            )
        print(f"| {suite} | " + " | ".join(cells) + " |")
    print(f"\nwritten to {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
