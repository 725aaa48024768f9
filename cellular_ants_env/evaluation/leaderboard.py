"""The leaderboard: evaluate policies on the protocol, log every episode, write the tables.

``run_leaderboard`` appends the episodes it has not logged yet to ``episodes.jsonl`` (so a
killed run resumes where it stopped), then writes ``LEADERBOARD.md`` and ``LEADERBOARD.csv``
(per policy and suite: IQM and mean with 95% stratified bootstrap intervals, and success
normalised to the CA rules) and the plots, all from the log.
"""

from __future__ import annotations

import csv
import io
from pathlib import Path
from typing import Any

from cellular_ants_env.evaluation.log import EpisodeLog, record_key
from cellular_ants_env.evaluation.protocol import HEADLINE, PROTOCOL_VERSION, suites
from cellular_ants_env.evaluation.runner import (
    CHECKPOINT_PREFIX,
    DEFAULT_POLICIES,
    evaluate,
    file_hash,
    policy_factory,
)
from cellular_ants_env.evaluation.stats import aggregate, label, normalise
from cellular_ants_env.files import write_text

REFERENCE = "ca_rules"


def run_leaderboard(
    out: str | Path,
    policies: tuple[str, ...] = DEFAULT_POLICIES,
    checkpoints: tuple[str, ...] = (),
    quick: bool = False,
    workers: int = 1,
    progress: bool = True,
    plots: bool = True,
) -> list[dict[str, Any]]:
    """Evaluate ``policies`` (and checkpoints, each loaded by ``load_checkpoint``) on the protocol.

    Returns the aggregated rows. Episodes already in ``out/episodes.jsonl`` are not run again.
    """
    out = Path(out)
    for spec in policies:
        policy_factory(spec)
    entries: list[tuple[str, str | None]] = [(p, None) for p in policies]
    for path in checkpoints:
        policy = f"{CHECKPOINT_PREFIX}{path}"
        policy_factory(policy)  # loads it safely and checks it fits, before anything is written
        entries.append((policy, file_hash(path)))
    wanted: set[tuple[Any, ...]] = set()
    with EpisodeLog(out / "episodes.jsonl") as log:  # one writer at a time
        for policy, checkpoint in entries:
            for suite in suites(quick):
                keys = {
                    (PROTOCOL_VERSION, policy, checkpoint, suite.name, sc, seed, suite.backend): (sc, seed)
                    for sc, seed in suite.episodes
                }
                wanted.update(keys)
                todo = [pair for key, pair in keys.items() if key not in log]
                if todo:
                    evaluate(
                        policy,
                        [],
                        episodes=todo,
                        backend=suite.backend,
                        workers=workers,
                        suite=suite.name,
                        checkpoint=checkpoint,
                        progress=progress,
                        on_record=log.append,
                    )
        records = [r for r in log.records if record_key(r) in wanted]
        notes = []
        if log.duplicates:
            notes.append(f"{log.duplicates} duplicate record(s) in episodes.jsonl were counted once.")
        if log.set_aside:
            notes.append(f"{log.set_aside} torn line(s) were set aside in episodes.jsonl.corrupt.")
    rows = aggregate(records)
    write_text(out / "LEADERBOARD.md", markdown_table(rows) + "".join(f"\n{n}\n" for n in notes))
    write_text(out / "LEADERBOARD.csv", csv_table(rows))
    for note in notes:
        print(note)
    if plots:
        from cellular_ants_env.evaluation.plots import write_plots

        write_plots(rows, records, out)
    return rows


def markdown_table(rows: list[dict[str, Any]]) -> str:
    """Per policy and suite: IQM [95% CI] of the headline metrics, success vs the CA rules."""
    success = normalise(rows, REFERENCE, "success", "mean")
    makespan = normalise(rows, REFERENCE, "makespan_ratio")
    head = " | ".join(f"{m} IQM [95% CI]" for m in HEADLINE)
    lines = [
        f"Protocol {PROTOCOL_VERSION}. IQM and 95% stratified bootstrap intervals over episodes. Normalised to the "
        "CA rules: 'success / CA' is the success mean over theirs (higher is better), 'makespan / CA' the "
        "makespan-ratio IQM over theirs (lower is better). Per-episode records: episodes.jsonl.",
        "",
        f"| policy | suite | episodes | {head} | success mean [95% CI] | success / CA | makespan / CA |",
        "|---|---|---:|" + "---:|" * (len(HEADLINE) + 3),
    ]

    def shown(value: float | None) -> str:
        return "-" if value is None else f"{value:.2f}"

    for r in rows:
        cells = [f"{r[m]['iqm'].value:.3f} [{r[m]['iqm'].low:.3f}, {r[m]['iqm'].high:.3f}]" for m in HEADLINE]
        key = (r["policy"], r["suite"])
        mean = r["success"]["mean"]
        normalised = f"{shown(success.get(key))} | {shown(makespan.get(key))}"
        lines.append(
            f"| {r['policy']} | {r['suite']} | {r['episodes']} | {' | '.join(cells)} "
            f"| {mean.value:.3f} [{mean.low:.3f}, {mean.high:.3f}] | {normalised} |"
        )
    return "\n".join(lines) + "\n"


def csv_table(rows: list[dict[str, Any]]) -> str:
    buffer = io.StringIO()
    writer = csv.writer(buffer)
    header = ["policy", "suite", "episodes"]
    for m in HEADLINE:
        header += [f"{m}_iqm", f"{m}_iqm_low", f"{m}_iqm_high", f"{m}_mean", f"{m}_mean_low", f"{m}_mean_high"]
    success = normalise(rows, REFERENCE, "success", "mean")
    makespan = normalise(rows, REFERENCE, "makespan_ratio")
    writer.writerow([*header, "success_mean_over_ca", "makespan_ratio_iqm_over_ca"])
    for r in rows:
        values: list[Any] = [r["policy"], r["suite"], r["episodes"]]
        for m in HEADLINE:
            values += [
                r[m]["iqm"].value,
                r[m]["iqm"].low,
                r[m]["iqm"].high,
                r[m]["mean"].value,
                r[m]["mean"].low,
                r[m]["mean"].high,
            ]
        key = (r["policy"], r["suite"])
        extra = [success.get(key), makespan.get(key)]
        writer.writerow([*values, *("" if v is None else v for v in extra)])
    return buffer.getvalue()


__all__ = ["DEFAULT_POLICIES", "csv_table", "label", "markdown_table", "run_leaderboard"]
