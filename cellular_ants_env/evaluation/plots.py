"""Leaderboard plots (matplotlib, imported here only): success and makespan per suite with
95% intervals, and a performance profile."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from cellular_ants_env.evaluation.improvement import interval_estimates, rliable
from cellular_ants_env.evaluation.stats import label
from cellular_ants_env.files import atomic_path


def _matplotlib() -> Any:
    try:
        import matplotlib
    except ImportError:
        raise ImportError("the leaderboard plots need matplotlib: pip install 'cellular-ants-env[bench]'") from None
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def require() -> None:
    """Raise ImportError (naming the extra) unless matplotlib and rliable are installed."""
    _matplotlib()
    rliable()


def performance_profile(
    scores: np.ndarray, taus: np.ndarray, reps: int = 1000, seed: int = 0
) -> tuple[np.ndarray, np.ndarray]:
    """The share of ``scores`` above each of ``taus`` and its 95% bootstrap band ``(2, taus)``
    (rliable's score distribution and interval estimate, seeded)."""
    library, _ = rliable()
    point, band = interval_estimates(
        {"p": np.asarray(scores, dtype=np.float64).reshape(-1, 1)},
        lambda s: library.score_distributions(s, taus),
        reps,
        seed,
    )
    return np.asarray(point["p"], dtype=np.float64), np.asarray(band["p"], dtype=np.float64)


def _save(fig: Any, path: Path) -> None:
    with atomic_path(path) as tmp:
        fig.savefig(tmp, dpi=110, bbox_inches="tight", format="png")


def write_plots(rows: list[dict[str, Any]], records: list[dict[str, Any]], out: Path, suffix: str = "") -> list[Path]:
    """``success.png``, ``makespan.png`` and ``profile.png`` in ``out`` (``success_quick.png``
    etc. with ``suffix="_quick"``)."""
    plt = _matplotlib()
    policies = sorted({r["policy"] for r in rows})
    suites = list(dict.fromkeys(r["suite"] for r in rows))
    written = []
    makespan = ("makespan_ratio", "iqm", "makespan / lower bound (IQM, 95% CI)", f"makespan{suffix}.png")
    if any("makespan_vs_planner" in r for r in rows):  # protocol 4: against the planner, episode by episode
        makespan = ("makespan_vs_planner", "iqm", "makespan / planner's (IQM, 95% CI)", f"makespan{suffix}.png")
    for metric, statistic, title, name in (
        ("success", "mean", "episodes with every robot home (mean, 95% CI)", f"success{suffix}.png"),
        makespan,
    ):
        fig, ax = plt.subplots(figsize=(1.6 + 1.3 * len(suites), 3.2))
        width = 0.8 / max(len(policies), 1)
        for k, policy in enumerate(policies):
            est = [
                next(
                    (r[metric][statistic] for r in rows if r["policy"] == policy and r["suite"] == s and metric in r),
                    None,
                )
                for s in suites
            ]
            x = np.arange(len(suites)) + (k - (len(policies) - 1) / 2) * width
            values = np.array([e.value if e else np.nan for e in est])
            err = np.array([[e.value - e.low, e.high - e.value] if e else [0, 0] for e in est]).T
            ax.bar(x, values, width, yerr=err, capsize=3, label=policy)
        ax.set_xticks(np.arange(len(suites)), suites)
        ax.set_title(title)
        ax.legend(fontsize=8)
        _save(fig, out / name)
        plt.close(fig)
        written.append(out / name)
    # performance profile: share of episodes whose share of robots home exceeds tau, with
    # rliable's bootstrap band (the episodes of every suite pooled: one task)
    fig, ax = plt.subplots(figsize=(4.5, 3.2))
    taus = np.linspace(0, 1, 101)
    for policy in policies:
        scores = np.array([r["metrics"]["success_rate"] for r in records if label(r) == policy])
        if len(scores):
            profile, band = performance_profile(scores, taus)
            (line,) = ax.plot(taus, profile, label=policy)
            ax.fill_between(taus, band[0], band[1], color=line.get_color(), alpha=0.2, linewidth=0)
    ax.set_xlabel("tau (share of robots home)")
    ax.set_ylabel("episodes with more than tau home")
    ax.set_title("performance profile (all suites, 95% CI)")
    ax.legend(fontsize=8)
    _save(fig, out / f"profile{suffix}.png")
    plt.close(fig)
    written.append(out / f"profile{suffix}.png")
    return written
