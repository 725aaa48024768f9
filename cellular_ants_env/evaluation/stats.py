"""Aggregate episode records: proportions with Wilson intervals, mean and IQM with 95%
stratified bootstrap confidence intervals, and how many distinct outcomes a suite holds.

* A success rate is a proportion (each episode 0 or 1): its interval is Wilson's score interval
  (``scipy.stats.binomtest(...).proportion_ci(method="wilson")``), which does not collapse to
  [1, 1] at 100 of 100 as a bootstrap does. Two proportions per row: ``success`` (every robot
  home) and ``clean`` (every robot home and no collision).
* Every other metric gets its mean and its interquartile mean (IQM, the mean of the middle 50%,
  robust to outliers; the practice of rliable and BenchMARL), each with a scipy bootstrap
  interval (percentile method), resampling episodes within each scenario of a suite
  (stratified) when every scenario has several episodes, and across the suite's episodes
  otherwise (one episode per procedural map). The mean is always shown beside the IQM: an IQM
  of 0 collisions can hide a mean of 0.4.
* ``distinct``: how many different outcomes (the metric values of an episode) the episodes of a
  row hold. A deterministic policy on a fixed map gives the same outcome for every seed, so 60
  episodes may hold 3 outcomes: the tables say so.

Scores can be normalised by a reference policy's (the CA rules).
"""

from __future__ import annotations

from collections import Counter, defaultdict
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np

try:
    from scipy import stats
except ImportError:  # pragma: no cover - depends on the installed extras
    raise ImportError("the leaderboard statistics need scipy: pip install 'cellular-ants-env[bench]'") from None

from cellular_ants_env.evaluation.protocol import HEADLINE
from cellular_ants_env.training.shipped import row_name


def iqm(values: np.ndarray) -> float:
    """Interquartile mean (``scipy.stats.trim_mean`` cutting 25% at each end)."""
    return float(stats.trim_mean(np.asarray(values, dtype=np.float64), 0.25))


@dataclass(frozen=True)
class Estimate:
    """A point estimate with its 95% confidence interval."""

    value: float
    low: float
    high: float


def bootstrap(strata: list[np.ndarray], statistic: str, seed: int = 0, resamples: int = 2000) -> Estimate:
    """``statistic`` (``"mean"`` or ``"iqm"``) of the pooled strata, with a 95% stratified
    bootstrap interval (each stratum resampled on its own)."""
    pooled = np.concatenate(strata)
    func = np.mean if statistic == "mean" else iqm
    value = float(func(pooled))
    if len(pooled) < 2 or np.all(pooled == pooled[0]):
        return Estimate(value, value, value)
    if any(len(s) < 2 for s in strata):
        strata = [pooled]

    def pooled_statistic(*samples: np.ndarray, axis: int = -1) -> np.ndarray:
        data = np.concatenate(samples, axis=axis)
        if statistic == "mean":
            return np.mean(data, axis=axis)
        return stats.trim_mean(data, 0.25, axis=axis)

    result = stats.bootstrap(
        tuple(strata),
        pooled_statistic,
        n_resamples=resamples,
        confidence_level=0.95,
        method="percentile",
        vectorized=True,
        rng=np.random.default_rng(seed),
    )
    return Estimate(value, float(result.confidence_interval.low), float(result.confidence_interval.high))


def wilson(successes: int, trials: int) -> Estimate:
    """The proportion ``successes / trials`` with its 95% Wilson score interval."""
    if trials <= 0:
        raise ValueError(f"wilson: trials must be at least 1, got {trials}")
    if not 0 <= successes <= trials:
        raise ValueError(f"wilson: successes must lie in 0..{trials}, got {successes}")
    ci = stats.binomtest(successes, trials).proportion_ci(confidence_level=0.95, method="wilson")
    return Estimate(successes / trials, float(ci.low), float(ci.high))


#: Proportions of a row: name -> whether an episode counts.
PROPORTIONS: dict[str, Callable[[dict[str, Any]], bool]] = {
    "success": lambda m: float(m["success"]) >= 1.0,
    "clean": lambda m: float(m["success"]) >= 1.0 and float(m["collisions"]) == 0.0,
}


def seed_bootstrap(runs: list[list[np.ndarray]], statistic: str, seed: int = 0, resamples: int = 2000) -> Estimate:
    """``statistic`` (``"mean"`` or ``"iqm"``) of the pooled values of several training seeds,
    with a 95% interval across seeds and episodes: each resample draws the seeds with
    replacement, then each drawn seed's episodes with replacement, within each stratum
    (``runs[m][k]``: seed ``m``'s values in stratum ``k``, the same counts for every seed), or
    across the seed's episodes when a stratum holds one episode; percentile interval."""
    pooled = np.concatenate([np.concatenate(run) for run in runs])
    value = float(np.mean(pooled) if statistic == "mean" else iqm(pooled))
    if len(pooled) < 2 or np.all(pooled == pooled[0]):
        return Estimate(value, value, value)
    if any(len(stratum) < 2 for stratum in runs[0]):
        runs = [[np.concatenate(run)] for run in runs]
    rng = np.random.default_rng(seed)
    n_seeds = len(runs)
    picks = rng.integers(n_seeds, size=(resamples, n_seeds))
    parts = []
    for k in range(len(runs[0])):
        values = np.stack([run[k] for run in runs])  # (seeds, episodes of the stratum)
        n = values.shape[1]
        episodes = rng.integers(n, size=(resamples, n_seeds, n))
        parts.append(values[picks[:, :, None], episodes].reshape(resamples, n_seeds * n))
    data = np.concatenate(parts, axis=1)
    per = data.mean(axis=1) if statistic == "mean" else stats.trim_mean(data, 0.25, axis=1)
    low, high = np.percentile(per, [2.5, 97.5])
    return Estimate(value, float(low), float(high))


def _seed_runs(eps: list[dict[str, Any]]) -> dict[tuple[str, Any], list[dict[str, Any]]]:
    """The episodes of a row by training seed (policy name and checkpoint of each record)."""
    runs: dict[tuple[str, Any], list[dict[str, Any]]] = defaultdict(list)
    for e in eps:
        runs[(str(e["policy"]), e.get("checkpoint"))].append(e)
    return dict(sorted(runs.items(), key=lambda item: (item[0][0], str(item[0][1]))))


def _strata(eps: list[dict[str, Any]], value: Callable[[dict[str, Any]], float]) -> list[np.ndarray]:
    """``value(metrics)`` of each episode, by scenario (sorted), as arrays."""
    by_scenario: dict[str, list[float]] = defaultdict(list)
    for e in eps:
        by_scenario[e["scenario"]].append(float(value(e["metrics"])))
    return [np.array(v) for _, v in sorted(by_scenario.items())]


def versus(records: list[dict[str, Any]], reference: str, pairs: tuple[tuple[str, str], ...]) -> list[dict[str, Any]]:
    """``records`` with, for each ``(metric, name)`` of ``pairs``, ``metrics[name]`` = the
    record's ``metric`` over the ``reference`` policy's on the same episode (protocol, suite,
    scenario, seed, backend); records without such a reference episode are returned as they are."""

    def key(r: dict[str, Any]) -> tuple[Any, ...]:
        return (r["protocol"], r["suite"], r["scenario"], r["seed"], r["backend"])

    ref = {key(r): r["metrics"] for r in records if label(r) == reference}
    out = []
    for r in records:
        base = ref.get(key(r))
        if base is None or any(metric not in r["metrics"] or metric not in base for metric, _ in pairs):
            out.append(r)
            continue
        metrics = dict(r["metrics"])
        for metric, name in pairs:
            metrics[name] = float(r["metrics"][metric]) / max(float(base[metric]), 1.0)
        out.append({**r, "metrics": metrics})
    return out


def _metric(name: str) -> Callable[[dict[str, Any]], float]:
    return lambda m: float(m[name])


def aggregate(records: list[dict[str, Any]], metrics: tuple[str, ...] = HEADLINE) -> list[dict[str, Any]]:
    """One row per (policy, suite): episodes, training seeds, distinct outcomes, the proportions
    ``success`` and ``clean`` (``{"mean": Wilson estimate}``) and, for every other metric, mean
    and IQM with bootstrap CIs (``{"mean": ..., "iqm": ...}``).

    A row of a learned baseline over several training seeds (its members' records, see
    ``label``) that ran the same episodes gets intervals across seeds and episodes
    (``seed_bootstrap``); a proportion's interval is the wider of that and the Wilson interval
    of the pooled episodes (which does not collapse at 300 of 300), and ``by_seed`` holds each
    seed's all-home rate."""
    groups: dict[tuple[str, str], list[dict[str, Any]]] = defaultdict(list)
    for r in records:
        groups[(label(r), r["suite"])].append(r)
    rows = []
    for (policy, suite), eps in sorted(groups.items()):
        outcomes = {(e["scenario"], tuple(sorted(e["metrics"].items()))) for e in eps}
        runs = _seed_runs(eps)
        row: dict[str, Any] = {
            "policy": policy,
            "suite": suite,
            "episodes": len(eps),
            "seeds": len(runs),
            "distinct": len(outcomes),
        }
        counts_of = [sorted(Counter(e["scenario"] for e in run).items()) for run in runs.values()]
        across = len(runs) > 1 and all(c == counts_of[0] for c in counts_of)
        for name, counts in PROPORTIONS.items():
            pooled = wilson(sum(counts(e["metrics"]) for e in eps), len(eps))
            if across:
                boot = seed_bootstrap([_strata(run, counts) for run in runs.values()], "mean")
                pooled = Estimate(pooled.value, min(pooled.low, boot.low), max(pooled.high, boot.high))
            row[name] = {"mean": pooled}
        row["by_seed"] = [sum(PROPORTIONS["success"](e["metrics"]) for e in run) / len(run) for run in runs.values()]
        for metric in metrics:
            if metric in PROPORTIONS:
                continue
            if not all(metric in e["metrics"] for e in eps):  # e.g. no reference episode to compare with
                continue
            if across:
                split = [_strata(run, _metric(metric)) for run in runs.values()]
                row[metric] = {"mean": seed_bootstrap(split, "mean"), "iqm": seed_bootstrap(split, "iqm")}
            else:
                strata = _strata(eps, _metric(metric))
                row[metric] = {"mean": bootstrap(strata, "mean"), "iqm": bootstrap(strata, "iqm")}
        rows.append(row)
    return rows


def label(record: dict[str, Any]) -> str:
    """A policy's name in tables: a learned baseline's name for each of its training seeds'
    members (``"ppo/seed1"`` -> ``"ppo"``), else the name plus the checkpoint hash's first 8
    digits when there is one."""
    row = row_name(str(record["policy"]))
    if row is not None:
        return row
    checkpoint = record.get("checkpoint")
    return f"{record['policy']}@{checkpoint[:8]}" if checkpoint else str(record["policy"])


def normalise(
    rows: list[dict[str, Any]], reference: str, metric: str, statistic: str = "iqm"
) -> dict[tuple[str, str], float | None]:
    """``statistic`` of ``metric`` of each (policy, suite) over the reference policy's (None if 0)."""
    ref = {r["suite"]: r[metric][statistic].value for r in rows if r["policy"] == reference and metric in r}
    out: dict[tuple[str, str], float | None] = {}
    for r in rows:
        base = ref.get(r["suite"])
        out[(r["policy"], r["suite"])] = r[metric][statistic].value / base if base and metric in r else None
    return out
