"""Probability of improvement over the CA rules, suite by suite, with rliable.

For a policy X and the reference Y on one suite, rliable's ``probability_of_improvement`` is
the chance that an episode of X scores more than an episode of Y on the same task (ties count
one half: the Mann-Whitney U statistic over the pairs), averaged over the tasks, with a 95%
stratified bootstrap interval (``rliable.library.get_interval_estimates``). Our tasks and runs:

* a suite whose scenarios each hold the same number (two or more) of episodes: a task per
  scenario, a run per episode seed;
* otherwise (a family: one episode per procedural map): one task, a run per map;
* a learned baseline's row stacks its training seeds' runs (rliable resamples the two
  matrices independently, each within its tasks, so their numbers of runs may differ).

Only the episodes both rows ran count. The score is ``success_rate`` (the share of robots
home) by default: higher is better. rliable (with arch, statsmodels and pandas) comes with the
``bench`` extra; it is imported here only.

rliable 1.2's bootstraps draw from numpy's global generator whatever ``random_state`` says:
``interval_estimates`` seeds it for the call and puts its state back, so the same records give
the same intervals in every process and a caller's own ``np.random`` stream is left as it was.
"""

from __future__ import annotations

import warnings
from collections import defaultdict
from collections.abc import Callable, Mapping
from typing import Any

import numpy as np

from cellular_ants_env.evaluation.stats import Estimate, label

#: The rows of the improvement table are compared with this policy's.
IMPROVEMENT_REFERENCE = "ca_rules"


def rliable() -> tuple[Any, Any]:
    try:
        from rliable import library, metrics
    except ImportError:
        raise ImportError(
            "the leaderboard's probability of improvement and performance profile need rliable: "
            "pip install 'cellular-ants-env[bench]'"
        ) from None
    return library, metrics


def interval_estimates(
    scores: Mapping[str, Any], func: Callable[..., Any], reps: int, seed: int = 0
) -> tuple[dict[str, Any], dict[str, Any]]:
    """``rliable.library.get_interval_estimates`` (percentile, 95%) made reproducible: numpy's
    global generator seeded with ``seed`` for the call, its state restored after."""
    library, _ = rliable()
    state = np.random.get_state()  # noqa: NPY002 (rliable draws from the global generator)
    try:
        np.random.seed(seed)  # noqa: NPY002
        with warnings.catch_warnings():  # arch's note that RandomState will give way to Generator
            warnings.simplefilter("ignore", FutureWarning)
            return library.get_interval_estimates(scores, func, reps=reps, random_state=np.random.RandomState(seed))
    finally:
        np.random.set_state(state)  # noqa: NPY002


Key = tuple[str, Any]  # (scenario, seed)


def _runs(records: list[dict[str, Any]], metric: str) -> dict[tuple[str, str], dict[tuple[str, Any], dict[Key, float]]]:
    """``{(row label, suite): {(policy, checkpoint): {(scenario, seed): score}}}``."""
    out: dict[tuple[str, str], dict[tuple[str, Any], dict[Key, float]]] = defaultdict(lambda: defaultdict(dict))
    for r in records:
        if metric in r["metrics"]:
            run = (str(r["policy"]), r.get("checkpoint"))
            out[(label(r), r["suite"])][run][(r["scenario"], r["seed"])] = float(r["metrics"][metric])
    return out


def _tasks(keys: set[Key]) -> list[list[Key]]:
    """The episodes of each task, in a fixed order: a task per scenario when every scenario holds
    the same number (at least 2) of them, else one task."""
    by_scenario: dict[str, list[Key]] = defaultdict(list)
    for key in sorted(keys, key=lambda k: (k[0], str(k[1]))):
        by_scenario[key[0]].append(key)
    sizes = {len(v) for v in by_scenario.values()}
    if len(sizes) == 1 and sizes.pop() >= 2:
        return [by_scenario[s] for s in sorted(by_scenario)]
    return [[k for s in sorted(by_scenario) for k in by_scenario[s]]]


def score_matrices(
    runs: dict[tuple[str, Any], dict[Key, float]], reference: dict[Key, float]
) -> tuple[np.ndarray, np.ndarray] | None:
    """rliable's ``(runs, tasks)`` matrices of a row and of the reference over the episodes both
    ran (None when they share none): the row's training seeds stacked."""
    common = set(reference)
    for scores in runs.values():
        common &= set(scores)
    if not common:
        return None
    tasks = _tasks(common)
    x = np.concatenate([np.array([[s[k] for k in task] for task in tasks]).T for s in runs.values()])
    y = np.array([[reference[k] for k in task] for task in tasks]).T
    return x, y


def probability_of_improvement(
    records: list[dict[str, Any]],
    reference: str = IMPROVEMENT_REFERENCE,
    metric: str = "success_rate",
    reps: int = 1000,
    seed: int = 0,
) -> list[dict[str, Any]]:
    """One entry per (row, suite) other than the reference's: ``policy``, ``suite``,
    ``episodes`` (the episodes compared, per training seed), ``tasks`` and ``p`` (an
    ``Estimate``: P(row > reference) with its 95% interval)."""
    if reps < 1:
        raise ValueError(f"reps must be at least 1, got {reps}")
    _, metrics = rliable()
    grouped = _runs(records, metric)
    out = []
    for (policy, suite), runs in sorted(grouped.items()):
        ref_runs = grouped.get((reference, suite))
        if policy == reference or not ref_runs:
            continue
        matrices = score_matrices(runs, next(iter(ref_runs.values())))
        if matrices is None:
            continue
        x, y = matrices
        point, interval = interval_estimates({"p": [x, y]}, metrics.probability_of_improvement, reps, seed)
        low, high = np.asarray(interval["p"], dtype=np.float64).reshape(2)
        out.append(
            {
                "policy": policy,
                "suite": suite,
                "episodes": y.size,
                "tasks": x.shape[1],
                "p": Estimate(float(point["p"]), float(low), float(high)),
            }
        )
    return out


def improvement_table(entries: list[dict[str, Any]], reference: str = IMPROVEMENT_REFERENCE) -> str:
    """A markdown table: a line per suite, a column per policy, P(policy > reference) [95% CI]."""
    policies = sorted({e["policy"] for e in entries})
    suites = list(dict.fromkeys(e["suite"] for e in sorted(entries, key=lambda e: e["suite"])))
    cell = {(e["policy"], e["suite"]): e["p"] for e in entries}
    lines = [
        f"Probability of improvement over `{reference}` (rliable): the chance that an episode of the "
        f"column's policy brings home a larger share of robots than `{reference}` on the same task "
        "(ties count one half), averaged over the suite's tasks (its scenarios, or its maps as one "
        "task for a family), with a 95% stratified bootstrap interval. Above 0.5: better more often "
        "than worse.",
        "",
        "| suite | " + " | ".join(policies) + " |",
        "|---|" + "---:|" * len(policies),
    ]
    for suite in suites:
        values = [cell.get((p, suite)) for p in policies]
        shown = ["-" if v is None else f"{v.value:.2f} [{v.low:.2f}, {v.high:.2f}]" for v in values]
        lines.append(f"| {suite} | " + " | ".join(shown) + " |")
    return "\n".join(lines) + "\n"
