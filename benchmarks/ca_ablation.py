"""Each addition to the chapter's rules ablated on every trainable family: the CA-rule policy
with all additions (``rules="extended"``), with the chapter's rules only, and with each
addition switched off (``without=(name,)``, and what needs it), on the first ``--maps`` seeds
of each family's training range (what rule design may look at: the default) or of its
held-out range (``--seeds heldout``). The out-of-distribution kinds refuse training seeds and
are left out of both. Writes ``benchmarks/results/ca_ablation_<seeds>.json`` and prints a table
of all home / clean per family (clean: every robot home and no collision).

    python benchmarks/ca_ablation.py                   # training seeds, 30 maps (about 6 minutes)
    python benchmarks/ca_ablation.py --seeds heldout   # held-out seeds
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path
from typing import Any

import cellular_ants_env as ca
from cellular_ants_env.evaluation.stats import PROPORTIONS
from cellular_ants_env.files import write_text
from cellular_ants_env.policies import CARulePolicy
from cellular_ants_env.policies.rules import ADDITIONS, DECLARED
from cellular_ants_env.rollout import rollout
from cellular_ants_env.scenarios import FAMILIES
from cellular_ants_env.speed import machine

RESULTS = Path(__file__).resolve().parent / "results"
SEED_RANGES = ("training", "heldout")


def configs() -> dict[str, dict[str, Any]]:
    """Label -> the policy's keyword arguments: extended, paper, and each addition off (with the
    additions that need it, which cannot run without it)."""
    out: dict[str, dict[str, Any]] = {"extended": {}, "paper": {"rules": "paper"}}
    for name in ADDITIONS:
        needing = tuple(a.name for a in DECLARED if name in a.needs)
        out[f"-{name}"] = {"without": (name, *needing)}
    return out


def run_one(job: tuple[str, int, str]) -> dict[str, Any]:
    family, seed, label = job
    env = ca.parallel_env(f"{family}/{seed}")
    record = rollout(env, CARulePolicy(env, seed=0, **configs()[label]), seed=0)
    counts = {name: counted(record.metrics) for name, counted in PROPORTIONS.items()}  # success, clean
    return {"family": family, "seed": seed, "config": label, **counts}


def table(result: dict[str, Any]) -> str:
    """All home / clean out of the maps, per family (rows) and configuration (columns); the
    docs make theirs from the JSON with this."""
    labels = list(result["configs"])
    cells: dict[tuple[str, str], list[dict[str, Any]]] = {}
    for row in result["episodes"]:
        cells.setdefault((row["family"], row["config"]), []).append(row)
    families = list(dict.fromkeys(row["family"] for row in result["episodes"]))
    lines = [
        f"all home / clean of {result['maps']} {result['seeds']} maps per family:",
        "",
        "| family | " + " | ".join(labels) + " |",
        "|---|" + "---:|" * len(labels),
    ]
    for family in families:
        shown = []
        for label in labels:
            rows = cells.get((family, label), [])
            shown.append(f"{sum(r['success'] for r in rows)} / {sum(r['clean'] for r in rows)}")
        lines.append(f"| {family} | " + " | ".join(shown) + " |")
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--seeds", choices=SEED_RANGES, default="training", help="the seed range (default training)")
    parser.add_argument("--maps", type=int, default=30, help="maps per family (default 30)")
    parser.add_argument("--workers", type=int, default=2, help="processes (default 2)")
    args = parser.parse_args(argv)
    if args.maps < 1:
        parser.error(f"--maps must be at least 1, got {args.maps}")
    families = [name for name, family in FAMILIES.items() if family.trainable]
    seeds = {
        name: list(
            (FAMILIES[name].train_seeds if args.seeds == "training" else FAMILIES[name].heldout_seeds)[: args.maps]
        )
        for name in families
    }
    labels = list(configs())
    jobs = [(f, s, c) for f in families for c in labels for s in seeds[f]]
    started = time.perf_counter()
    with ProcessPoolExecutor(max_workers=args.workers) as pool:
        episodes = list(pool.map(run_one, jobs, chunksize=8))
    result = {
        "machine": machine(),
        "date": time.strftime("%Y-%m-%d %H:%M:%S"),
        "seeds": args.seeds,
        "maps": args.maps,
        "configs": {
            label: {k: list(v) if isinstance(v, tuple) else v for k, v in kw.items()} for label, kw in configs().items()
        },
        "seconds": time.perf_counter() - started,
        "episodes": episodes,
    }
    out = RESULTS / f"ca_ablation_{args.seeds}.json"
    write_text(out, json.dumps(result, indent=1) + "\n")
    print(table(result))
    print(f"\n{len(episodes)} episodes in {result['seconds']:.0f} s; written to {out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
