"""The AEC form's speed: PettingZoo's own ``performance_benchmark`` on the native AEC env and on
PettingZoo's conversion of the ParallelEnv (``OrderEnforcingWrapper(parallel_to_aec(...))``,
what ``cellular_ants_env.env`` returned before 0.9), alternated.

``python benchmarks/aec_throughput.py [--repeats 3]`` runs each form ``repeats`` times, A B A B
(about 5 s a run: the benchmark's own budget), parses the turns and cycles a second it prints,
and writes ``benchmarks/results/aec_throughput.json`` with the medians and their ratio; it prints
the table (``table``; the docs make theirs from the JSON). CPU model and load are recorded.
"""

from __future__ import annotations

import argparse
import contextlib
import io
import json
import re
import statistics
import time
from pathlib import Path
from typing import Any

from pettingzoo.test import performance_benchmark
from pettingzoo.utils import conversions, wrappers

import cellular_ants_env as ca
from cellular_ants_env.files import write_text
from cellular_ants_env.speed import machine

RESULTS = Path(__file__).resolve().parent / "results" / "aec_throughput.json"
SCENARIOS = ("paper_rect", "open_256x256_r100")


def converted(scenario: str) -> Any:
    return wrappers.OrderEnforcingWrapper(conversions.parallel_to_aec(ca.parallel_env(scenario)))


def measure(make: Any, scenario: str) -> tuple[float, float]:
    """(turns, cycles) a second of one ``performance_benchmark`` run."""
    out = io.StringIO()
    with contextlib.redirect_stdout(out):
        performance_benchmark(make(scenario))
    text = out.getvalue()
    turns = float(re.search(r"([0-9.eE+]+) turns per second", text).group(1))  # type: ignore[union-attr]
    cycles = float(re.search(r"([0-9.eE+]+) cycles per second", text).group(1))  # type: ignore[union-attr]
    return turns, cycles


def table(result: dict[str, Any]) -> str:
    """The table of an ``aec_throughput.json``."""
    lines = [
        "| scenario | robots | form | turns/s | cycles/s | native / converted |",
        "|---|---:|---|---:|---:|---:|",
    ]
    for r in result["rows"]:
        for form in ("converted", "native"):
            ratio = f"{r['native']['cycles'] / r['converted']['cycles']:.1f}x" if form == "native" else ""
            lines.append(
                f"| {r['scenario']} | {r['robots']:,} | {form} | {r[form]['turns']:,.0f} | {r[form]['cycles']:,.0f} "
                f"| {ratio} |"
            )
    return "\n".join(lines)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=3)
    args = parser.parse_args()
    rows = []
    for scenario in SCENARIOS:
        runs: dict[str, list[tuple[float, float]]] = {"converted": [], "native": []}
        for _ in range(args.repeats):  # A B A B
            runs["converted"].append(measure(converted, scenario))
            runs["native"].append(measure(ca.env, scenario))
        row: dict[str, Any] = {"scenario": scenario, "robots": len(ca.parallel_env(scenario).possible_agents)}
        for form, values in runs.items():
            row[form] = {
                "turns": statistics.median(v[0] for v in values),
                "cycles": statistics.median(v[1] for v in values),
                "runs": values,
            }
        rows.append(row)
    result = {
        "machine": machine(),
        "date": time.strftime("%Y-%m-%d %H:%M:%S"),
        "repeats": args.repeats,
        "rows": rows,
    }
    write_text(RESULTS, json.dumps(result, indent=1) + "\n")
    print(table(result))


if __name__ == "__main__":
    main()
