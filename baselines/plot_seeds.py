"""Plot the validation curves of several training runs: per algorithm (or run group), the mean
over its seeds and the band between the lowest and highest seed (the runs' ``curve.jsonl``,
validation maps): one panel per validation family for the episodes with every robot home, and
one for the refused moves per episode (mean over the families).

python baselines/plot_seeds.py OUT.png RUN [RUN ...]

A run's group is its algorithm (``checkpoint.json``), or ``NAME`` when given as ``NAME=RUN``.
"""

from __future__ import annotations

import json
import sys
from collections import defaultdict
from pathlib import Path
from typing import Any

from cellular_ants_env.files import atomic_path


def points(run: Path) -> dict[int, dict[str, Any]]:
    """Steps -> {family: scores} and the mean refused moves, from a run's ``curve.jsonl`` (a
    curve of one family, written before ``eval.families``, is that family's)."""
    meta = json.loads((run / "checkpoint.json").read_text())
    family = meta["config"]["eval"].get("family", "mixed")
    out = {}
    for line in (run / "curve.jsonl").read_text().splitlines():
        if line.strip():
            row = json.loads(line)
            out[row["steps"]] = {"families": row.get("families", {family: row}), "collisions": row["collisions"]}
    return out


def value(point: dict[str, Any], family: str | None) -> float | None:
    """A point's all-home share on ``family``, or (None) its mean refused moves."""
    if family is None:
        return float(point["collisions"])
    found = point["families"].get(family)
    return None if found is None else float(found["success"])


def main(argv: list[str] | None = None) -> int:
    args = sys.argv[1:] if argv is None else argv
    if len(args) < 2:
        print(__doc__)
        return 2
    out = Path(args[0])
    curves: dict[str, list[dict[int, dict[str, Any]]]] = defaultdict(list)
    for arg in args[1:]:
        name, sep, path = arg.rpartition("=")
        run = Path(path)
        if not (run / "curve.jsonl").is_file():
            print(f"{run}: no curve.jsonl (a run folder of baselines/train_ppo.py)", file=sys.stderr)
            return 2
        group = name if sep else json.loads((run / "checkpoint.json").read_text()).get("algorithm", "ppo")
        curves[group].append(points(run))
    families = list(
        dict.fromkeys(f for seeds in curves.values() for s in seeds for p in s.values() for f in p["families"])
    )
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, len(families) + 1, figsize=(3.0 * (len(families) + 1), 3.0), squeeze=False)
    for group, seeds in curves.items():
        steps = sorted(set.intersection(*(set(s) for s in seeds)))  # points every seed reached
        x = [s / 1e6 for s in steps]
        panels: list[tuple[Any, str | None]] = [(axes[0][k], f) for k, f in enumerate(families)]
        panels.append((axes[0][-1], None))
        for ax, family in panels:
            kept: list[tuple[float, list[float]]] = []
            for xi, s in zip(x, steps, strict=True):
                got = [value(seed[s], family) for seed in seeds]
                if all(v is not None for v in got):
                    kept.append((xi, [float(v) for v in got if v is not None]))
            if not kept:
                continue
            xs = [xi for xi, _ in kept]
            line = ax.plot(xs, [sum(v) / len(v) for _, v in kept], marker="o", label=f"{group} ({len(seeds)} seeds)")[0]
            ax.fill_between(
                xs, [min(v) for _, v in kept], [max(v) for _, v in kept], alpha=0.25, color=line.get_color()
            )
    for k, family in enumerate(families):
        axes[0][k].set_title(f"all home: {family}", fontsize=9)
        axes[0][k].set_ylim(0, 1.02)
    axes[0][-1].set_title("refused moves per episode (mean)", fontsize=9)
    for ax in axes[0]:
        ax.set_xlabel("agent-steps (millions)", fontsize=8)
    axes[0][-1].legend(fontsize=7)
    fig.suptitle(
        "validation maps (seeds 2,000,000+, in no suite): mean over seeds, band = lowest to highest", fontsize=9, y=1.04
    )
    with atomic_path(out) as tmp:
        fig.savefig(tmp, dpi=100, bbox_inches="tight", format="png")
    print(f"written {out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
