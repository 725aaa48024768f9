"""Aggregate episode records: mean and IQM with 95% stratified bootstrap confidence intervals.

Statistics follow the practice of rliable and BenchMARL: the interquartile mean (IQM, the mean
of the middle 50%) is robust to outliers; intervals come from scipy's bootstrap (percentile
method), resampling episodes within each scenario of a suite (stratified) when every scenario
has several episodes, and across the suite's episodes otherwise (one episode per procedural
map). Scores can be normalised by a reference policy's IQM (the CA rules).
"""

from __future__ import annotations

from collections import defaultdict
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


def aggregate(records: list[dict[str, Any]], metrics: tuple[str, ...] = HEADLINE) -> list[dict[str, Any]]:
    """One row per (policy, suite): episodes, and mean and IQM with CIs for each metric."""
    groups: dict[tuple[str, str], list[dict[str, Any]]] = defaultdict(list)
    for r in records:
        groups[(label(r), r["suite"])].append(r)
    rows = []
    for (policy, suite), eps in sorted(groups.items()):
        row: dict[str, Any] = {"policy": policy, "suite": suite, "episodes": len(eps)}
        by_scenario: dict[str, list[float]] = defaultdict(list)
        for metric in metrics:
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
