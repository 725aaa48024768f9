"""The CA rules' worst remaining episode on each kind of map of protocol 4, drawn at its end.

For every suite of ``KIND_FAMILIES`` and ``OOD_FAMILIES``, the ``ca_rules`` record of the
leaderboard's log (protocol 4) with the fewest robots home (then the most refused moves) is
played again (episodes are deterministic per seed: the replay must end as logged, else the
script stops) and its last frame saved as ``failure_kind_<family>.png``; a Markdown table of the
episodes goes to ``failure_gallery.md`` and is printed.

    python benchmarks/failure_gallery.py                 # benchmarks/results
    python benchmarks/failure_gallery.py --results DIR
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path
from typing import Any

import cellular_ants_env as ca
from cellular_ants_env.evaluation.episode import policy_factory
from cellular_ants_env.evaluation.log import open_text
from cellular_ants_env.evaluation.protocol import ON_ARRIVAL
from cellular_ants_env.evaluation.registry import revision
from cellular_ants_env.files import write_text
from cellular_ants_env.render.png import save_png
from cellular_ants_env.rollout import rollout
from cellular_ants_env.scenarios.procedural import KIND_FAMILIES, OOD_FAMILIES

POLICY = "ca_rules"


def worst_episodes(log: Path) -> dict[str, dict[str, Any]]:
    """Per kind, the ``ca_rules`` protocol-4 record (of its current revision) with the fewest robots home, then the most
    refused moves (ties: the first scenario by name)."""
    worst: dict[str, dict[str, Any]] = {}
    kinds = set(KIND_FAMILIES) | set(OOD_FAMILIES)
    with open_text(log) as handle:  # the log, or its packed copy
        for line in handle:
            r = json.loads(line)
            if r.get("policy") != POLICY or r.get("protocol") != "4" or r.get("suite") not in kinds:
                continue
            if r.get("revision") != revision(POLICY):  # an earlier revision's episode
                continue
            m = r["metrics"]
            key = (m["success_rate"], -m["collisions"], r["scenario"])
            old = worst.get(r["suite"])
            if old is None or key < (old["metrics"]["success_rate"], -old["metrics"]["collisions"], old["scenario"]):
                worst[r["suite"]] = r
    return worst


def replay(record: dict[str, Any], path: Path) -> dict[str, Any]:
    """Play ``record``'s episode again and save its last frame; its metrics must be the logged ones."""
    env = ca.parallel_env(record["scenario"], render_mode="rgb_array", on_arrival=ON_ARRIVAL)
    metrics = rollout(env, policy_factory(POLICY)(env, seed=record["seed"]), record["seed"]).metrics
    for name in ("success_rate", "collisions", "makespan"):
        if metrics[name] != record["metrics"][name]:
            logged = record["metrics"][name]
            raise SystemExit(f"{record['scenario']}: the replay's {name} is {metrics[name]}, the log's {logged}")
    frame = env.render()
    assert frame is not None and not isinstance(frame, str)
    save_png(path, frame)
    return metrics


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--results", type=Path, default=Path(__file__).parent / "results")
    args = parser.parse_args(argv)
    worst = worst_episodes(args.results / "episodes.jsonl")
    lines = [
        "| kind | episode | robots home | refused moves | steps | picture |",
        "|---|---|---:|---:|---:|---|",
    ]
    for kind in (*KIND_FAMILIES, *OOD_FAMILIES):
        if kind not in worst:
            continue
        record = worst[kind]
        picture = f"failure_kind_{kind}.png"
        m = replay(record, args.results / picture)
        home = round(m["success_rate"] * record["params"]["n_robots"])
        lines.append(
            f"| {kind} | `{record['scenario']}` | {home}/{record['params']['n_robots']} | {m['collisions']} "
            f"| {m['steps']} | ![{kind}]({picture}) |"
        )
    table = "\n".join(lines) + "\n"
    write_text(args.results / "failure_gallery.md", table)
    print(table)
    return 0


if __name__ == "__main__":
    sys.exit(main())
