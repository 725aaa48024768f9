"""The leaderboard: evaluate policies on the protocol, log every episode, write the tables.

``run_leaderboard`` appends the episodes it has not logged yet to ``episodes.jsonl`` (so a
killed run resumes where it stopped; a folder with ``episodes.jsonl.xz`` alone is unpacked
first, and the ``.xz`` is rewritten when the run appended to it), then writes ``LEADERBOARD.md`` and ``LEADERBOARD.csv``
(per policy and suite: IQM and mean with 95% stratified bootstrap intervals, and success
normalised to the CA rules) and the plots, all from the log.
"""

from __future__ import annotations

import contextlib
import csv
import io
import json
from collections.abc import Callable
from pathlib import Path
from typing import Any

from cellular_ants_env.errors import check_choice
from cellular_ants_env.evaluation.episode import CHECKPOINT_PREFIX, episode_key, file_hash, policy_factory
from cellular_ants_env.evaluation.export import EXPORT_FORMATS, marl_eval
from cellular_ants_env.evaluation.log import EpisodeLog, pack, record_key, stale
from cellular_ants_env.evaluation.protocol import (
    PROTOCOL_VERSION,
    PROTOCOL_VERSIONS,
    REFERENCE_PLANNER,
    VS_PLANNER,
    headline_of,
    suites,
)
from cellular_ants_env.evaluation.registry import CENTRALISED
from cellular_ants_env.evaluation.runner import DEFAULT_POLICIES, check_executor, evaluate
from cellular_ants_env.evaluation.stats import PROPORTIONS, Estimate, aggregate, label, normalise, versus
from cellular_ants_env.files import write_text
from cellular_ants_env.training.shipped import member_checkpoint, members, row_name

REFERENCE = "ca_rules"


def run_leaderboard(
    out: str | Path,
    policies: tuple[str, ...] = DEFAULT_POLICIES,
    checkpoints: tuple[str, ...] = (),
    quick: bool = False,
    workers: int = 1,
    progress: bool = True,
    plots: bool = True,
    version: str = PROTOCOL_VERSION,
    executor: str = "processes",
    ray_address: str | None = None,
    announce: Callable[[], None] | None = None,
    export: tuple[str, str | Path] | None = None,
    improvement: bool = False,
) -> list[dict[str, Any]]:
    """Evaluate ``policies`` (and checkpoints, each loaded by ``load_checkpoint``) on the protocol.

    Returns the aggregated rows. Episodes already in ``out/episodes.jsonl`` are not run again.
    ``announce`` is called once everything is checked and the log is open, before any episode.
    ``export=("marl-eval", FILE)`` also writes the table's episodes to ``FILE`` in marl-eval's
    JSON shape (:mod:`cellular_ants_env.evaluation.export`). ``improvement=True`` also writes
    ``<table>_improvement.md``: each row's probability of improvement over the CA rules per suite
    (rliable, :mod:`cellular_ants_env.evaluation.improvement`; about a second per cell).
    """
    out = Path(out)
    check_choice("protocol version", version, PROTOCOL_VERSIONS)
    check_executor(executor, ray_address)
    if export is not None:
        check_choice("export format", export[0], EXPORT_FORMATS)
        if not Path(export[1]).parent.is_dir():
            raise ValueError(f"export file {str(export[1])!r}: its folder does not exist")
    if plots:  # what the plots and the improvement table import is installed, before anything runs
        from cellular_ants_env.evaluation.plots import require

        require()
    elif improvement:
        from cellular_ants_env.evaluation.improvement import rliable

        rliable()
    entries = _entries(policies, checkpoints, version)
    wanted: set[tuple[Any, ...]] = set()
    session: contextlib.AbstractContextManager[Any] = contextlib.nullcontext()
    if executor == "ray":  # one Ray instance and one set of actors for every suite
        from cellular_ants_env.evaluation.distributed import RaySession

        session = RaySession(workers, ray_address)
    with EpisodeLog(out / "episodes.jsonl") as log, session:  # one writer at a time
        if announce is not None:
            announce()
        for policy, checkpoint in entries:
            for suite in suites(quick, version):
                keys = {
                    episode_key(version, policy, checkpoint, suite.name, sc, seed, suite.backend): (sc, seed)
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
                        protocol=version,
                        executor=executor,
                    )
        records = [r for r in log.records if record_key(r) in wanted]
        notes = []
        if log.duplicates:
            notes.append(f"{log.duplicates} duplicate record(s) in episodes.jsonl were counted once.")
        if log.set_aside:
            notes.append(f"{log.set_aside} torn line(s) were set aside in episodes.jsonl.corrupt.")
        if stale(log.path):  # the folder keeps its log packed (the committed results): refresh it
            pack(log.path)
    rows = table_rows(records, version)
    stem = table_stem(quick, version)
    table = markdown_table(rows, version, quick)
    write_text(out / f"{stem}.md", table + "".join(f"\n{n}\n" for n in notes))
    write_text(out / f"{stem}.csv", csv_table(rows, version))
    for note in notes:
        print(note)
    if export is not None:
        write_text(Path(export[1]), json.dumps(marl_eval(records), indent=1, sort_keys=True) + "\n")
    if improvement:
        from cellular_ants_env.evaluation.improvement import improvement_table, probability_of_improvement

        title = f"Protocol {version}{QUICK_TITLE if quick else ''}. "
        write_text(out / f"{stem}_improvement.md", title + improvement_table(probability_of_improvement(records)))
    if plots:
        from cellular_ants_env.evaluation.plots import write_plots

        suffix = table_stem(quick, version).removeprefix("LEADERBOARD")
        write_plots(rows, records, out, suffix=suffix)
    return rows


def _entries(policies: tuple[str, ...], checkpoints: tuple[str, ...], version: str) -> list[tuple[str, str | None]]:
    """``(policy spec, checkpoint hash)`` of every row's members, each checked (loaded) now: a
    learned baseline's shipped training seeds, each checkpoint, and from protocol 4 the planner
    every policy is compared with."""
    if version >= "4" and REFERENCE_PLANNER not in policies:
        policies = (*policies, REFERENCE_PLANNER)
    for spec in policies:
        policy_factory(spec)
    entries: list[tuple[str, str | None]] = []
    for spec in policies:  # a learned baseline: each shipped training seed, ranked as one row
        for member in members(spec):
            entries.append((member, file_hash(member_checkpoint(member)) if row_name(member) else None))
    for path in checkpoints:
        policy = f"{CHECKPOINT_PREFIX}{path}"
        policy_factory(policy)  # loads it safely and checks it fits, before anything is written
        entries.append((policy, file_hash(path)))
    return entries


#: The pairs (metric, its ratio to the planner's) of protocol 4's tables.
PLANNER_PAIRS = (("makespan", VS_PLANNER[0]), ("sum_of_costs", VS_PLANNER[1]))


def table_rows(records: list[dict[str, Any]], version: str) -> list[dict[str, Any]]:
    """The aggregated rows of protocol ``version``'s table (from protocol 4: each episode's
    makespan and sum of costs over the planner's on the same episode first)."""
    if version >= "4":
        records = versus(records, REFERENCE_PLANNER, PLANNER_PAIRS)
    return aggregate(records, headline_of(version))


def table_stem(quick: bool, version: str = PROTOCOL_VERSION) -> str:
    """The leaderboard's file name without suffix: a quick run never writes over the full table,
    nor a table of an earlier protocol over the current one (``LEADERBOARD_v3``)."""
    stem = "LEADERBOARD" if version == PROTOCOL_VERSION else f"LEADERBOARD_v{version}"
    return f"{stem}_quick" if quick else stem


#: What the title of a quick table adds.
QUICK_TITLE = " (QUICK: a few episodes per suite for a smoke test, not the leaderboard)"


def scores(version: str) -> tuple[str, ...]:
    """Metrics of protocol ``version``'s tables that are not proportions (mean and IQM each)."""
    return tuple(m for m in headline_of(version) if m not in PROPORTIONS)


def _ci(e: Estimate | None) -> str:
    return "-" if e is None else f"{e.value:.3f} [{e.low:.3f}, {e.high:.3f}]"


def _policy_cell(policy: str) -> str:
    return f"{policy} (centralised)" if policy in CENTRALISED else policy


def _suite_cell(suite: str, ood: set[str]) -> str:
    return f"{suite} (ood)" if suite in ood else suite


def markdown_table(rows: list[dict[str, Any]], version: str = PROTOCOL_VERSION, quick: bool = False) -> str:
    """Per policy and suite: the proportions with Wilson intervals, mean and IQM [95% CI] of the
    other headline metrics, the distinct outcomes, and success and makespan against the CA rules."""
    success = normalise(rows, REFERENCE, "success", "mean")
    makespan = normalise(rows, REFERENCE, "makespan_ratio")
    score_names = scores(version)
    ood = {s.name for s in suites(True, version) if s.ood}
    head = " | ".join(f"{m} mean [95% CI] | {m} IQM [95% CI]" for m in score_names)
    lines = [
        f"Protocol {version}{QUICK_TITLE if quick else ''}. 'all home' (every robot reached its nest) and "
        "'clean' (all home, no "
        "collision) are proportions of episodes with 95% Wilson intervals; the other metrics show the "
        "mean and the IQM, each with a 95% stratified bootstrap interval. 'distinct' counts the different "
        "outcomes among the episodes (a deterministic policy on one map gives one). Normalised to the CA "
        "rules: 'success / CA' is the all-home rate over theirs (higher is better), 'makespan / CA' the "
        "makespan-ratio IQM over theirs (lower is better). A learned baseline's row pools its shipped "
        "training seeds ('seeds'; 'all home by seed' lists each seed's rate): its intervals are across "
        "seeds and episodes (seeds resampled, then each seed's episodes), and a proportion's interval "
        "also holds the pooled Wilson interval. Per-episode records: episodes.jsonl."
        + (PROTOCOL_4_NOTE if version >= "4" else ""),
        "",
        f"| policy | suite | episodes | seeds | distinct | all home [95% CI] | clean [95% CI] | {head} "
        "| success / CA | makespan / CA | all home by seed |",
        "|---|---|---:|---:|---:|" + "---:|" * (2 + 2 * len(score_names) + 2) + "---|",
    ]

    def shown(value: float | None) -> str:
        return "-" if value is None else f"{value:.2f}"

    def by_seed(row: dict[str, Any]) -> str:
        return " / ".join(f"{v:.2f}" for v in row["by_seed"]) if row["seeds"] > 1 else "-"

    for r in rows:
        cells = [f"{_ci(r[m]['mean'])} | {_ci(r[m]['iqm'])}" if m in r else "- | -" for m in score_names]
        key = (r["policy"], r["suite"])
        lines.append(
            f"| {_policy_cell(r['policy'])} | {_suite_cell(r['suite'], ood)} | {r['episodes']} | {r['seeds']} "
            f"| {r['distinct']} "
            f"| {_ci(r['success']['mean'])} | {_ci(r['clean']['mean'])} | {' | '.join(cells)} "
            f"| {shown(success.get(key))} | {shown(makespan.get(key))} | {by_seed(r)} |"
        )
    return "\n".join(lines) + "\n"


#: What protocol 4's table says of its columns.
PROTOCOL_4_NOTE = (
    " Protocol 4: 'makespan_vs_planner' and 'sum_of_costs_vs_planner' are each episode's makespan"
    " and sum of costs over the centralised planner's on the same episode (1: as good as the planner);"
    " 'makespan_over_bound' is over a lower bound that holds whatever slots swap; 'collisions' are"
    " the refused moves. '(centralised)' marks a policy that reads the whole state, not observations;"
    " '(ood)' a kind of map with no training maps, out of distribution for every policy."
)


def csv_table(rows: list[dict[str, Any]], version: str = PROTOCOL_VERSION) -> str:
    buffer = io.StringIO()
    writer = csv.writer(buffer)
    score_names = scores(version)
    header = ["policy", "suite", "episodes", "seeds", "distinct"]
    for m in PROPORTIONS:
        header += [f"{m}_rate", f"{m}_low", f"{m}_high"]
    for m in score_names:
        header += [f"{m}_iqm", f"{m}_iqm_low", f"{m}_iqm_high", f"{m}_mean", f"{m}_mean_low", f"{m}_mean_high"]
    success = normalise(rows, REFERENCE, "success", "mean")
    makespan = normalise(rows, REFERENCE, "makespan_ratio")
    writer.writerow([*header, "success_rate_over_ca", "makespan_ratio_iqm_over_ca", "success_rate_by_seed"])
    for r in rows:
        values: list[Any] = [r["policy"], r["suite"], r["episodes"], r["seeds"], r["distinct"]]
        for m in PROPORTIONS:
            e = r[m]["mean"]
            values += [e.value, e.low, e.high]
        for m in score_names:
            if m not in r:
                values += [""] * 6
                continue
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
        seeds = " ".join(f"{v:.4f}" for v in r["by_seed"]) if r["seeds"] > 1 else ""
        writer.writerow([*values, *("" if v is None else v for v in extra), seeds])
    return buffer.getvalue()


__all__ = ["DEFAULT_POLICIES", "csv_table", "label", "markdown_table", "run_leaderboard"]
