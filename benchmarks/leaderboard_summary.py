"""The leaderboard at a glance, from ``LEADERBOARD.csv``: per suite and policy, the share of
episodes with every robot home, the share also clean (no refused move), and the IQM of the
makespan over the planner's on the same episode. Writes ``LEADERBOARD_summary.md`` next to the
CSV (the README shows it as it is) and prints it.

    python benchmarks/leaderboard_summary.py                       # benchmarks/results
    python benchmarks/leaderboard_summary.py --results DIR
"""

from __future__ import annotations

import argparse
import csv
import sys
from pathlib import Path

from cellular_ants_env.evaluation.protocol import suites
from cellular_ants_env.files import write_text

#: The columns, in this order, when their rows are in the table (the floors random and greedy
#: are in the full table only).
POLICIES = (
    "ca_rules",
    "ca_rules_paper",
    "imitation",
    "imitation_gru",
    "maskable_ppo",
    "mappo",
    "ppo",
    "pibt",
    "planner",
)


def summary(rows: list[dict[str, str]]) -> str:
    """The summary table of ``rows`` (the CSV's rows) as Markdown."""
    present = [p for p in POLICIES if any(r["policy"] == p for r in rows)]
    cell = {(r["policy"], r["suite"]): r for r in rows}
    ood = {s.name for s in suites(quick=True) if s.ood}
    head = " | ".join(f"{p} (centralised)" if p == "planner" else p for p in present)
    lines = [
        "Per cell: all home / clean / makespan over the planner's (IQM); '-' where a policy was not ranked.",
        "",
        f"| suite | {head} |",
        "|---|" + "---:|" * len(present),
    ]
    for suite in [s.name for s in suites(quick=True)]:
        values = []
        for policy in present:
            r = cell.get((policy, suite))
            if r is None:
                values.append("-")
                continue
            ratio = r.get("makespan_vs_planner_iqm") or ""
            shown = f"{float(ratio):.2f}" if ratio else "-"
            values.append(f"{float(r['success_rate']):.2f} / {float(r['clean_rate']):.2f} / {shown}")
        name = f"{suite} (ood)" if suite in ood else suite
        lines.append(f"| {name} | " + " | ".join(values) + " |")
    return "\n".join(lines) + "\n"


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--results", type=Path, default=Path(__file__).parent / "results")
    args = parser.parse_args(argv)
    with open(args.results / "LEADERBOARD.csv", newline="") as handle:
        rows = list(csv.DictReader(handle))
    table = summary(rows)
    write_text(args.results / "LEADERBOARD_summary.md", table)
    print(table)
    return 0


if __name__ == "__main__":
    sys.exit(main())
