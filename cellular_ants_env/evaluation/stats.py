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

from collections import defaultdict
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np

try:
    from scipy import stats
except ImportError:  # pragma: no cover - depends on the installed extras
    raise ImportError("the leaderboard statistics need scipy: pip install 'cellular-ants-env[bench]'") from None

from cellular_ants_env.evaluation.protocol import HEADLINE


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


def aggregate(records: list[dict[str, Any]], metrics: tuple[str, ...] = HEADLINE) -> list[dict[str, Any]]:
    """One row per (policy, suite): episodes, distinct outcomes, the proportions ``success`` and
    ``clean`` (``{"mean": Wilson estimate}``) and, for every other metric, mean and IQM with
    bootstrap CIs (``{"mean": ..., "iqm": ...}``)."""
    groups: dict[tuple[str, str], list[dict[str, Any]]] = defaultdict(list)
    for r in records:
        groups[(label(r), r["suite"])].append(r)
    rows = []
    for (policy, suite), eps in sorted(groups.items()):
        outcomes = {(e["scenario"], tuple(sorted(e["metrics"].items()))) for e in eps}
        row: dict[str, Any] = {"policy": policy, "suite": suite, "episodes": len(eps), "distinct": len(outcomes)}
        for name, counts in PROPORTIONS.items():
            row[name] = {"mean": wilson(sum(counts(e["metrics"]) for e in eps), len(eps))}
        by_scenario: dict[str, list[float]] = defaultdict(list)
        for metric in metrics:
            if metric in PROPORTIONS:
                continue
            by_scenario.clear()
            for e in eps:
                by_scenario[e["scenario"]].append(float(e["metrics"][metric]))
            strata = [np.array(v) for _, v in sorted(by_scenario.items())]
            row[metric] = {"mean": bootstrap(strata, "mean"), "iqm": bootstrap(strata, "iqm")}
        rows.append(row)
    return rows


def label(record: dict[str, Any]) -> str:
    """A policy's name in tables: the name, plus the checkpoint hash's first 8 digits."""
    checkpoint = record.get("checkpoint")
    return f"{record['policy']}@{checkpoint[:8]}" if checkpoint else str(record["policy"])


def normalise(
    rows: list[dict[str, Any]], reference: str, metric: str, statistic: str = "iqm"
) -> dict[tuple[str, str], float | None]:
    """``statistic`` of ``metric`` of each (policy, suite) over the reference policy's (None if 0)."""
    ref = {r["suite"]: r[metric][statistic].value for r in rows if r["policy"] == reference}
    out: dict[tuple[str, str], float | None] = {}
    for r in rows:
        base = ref.get(r["suite"])
        out[(r["policy"], r["suite"])] = r[metric][statistic].value / base if base else None
    return out
