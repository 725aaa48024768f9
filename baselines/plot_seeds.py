"""Plot the validation curves of several training runs: per algorithm, the mean over its seeds
and the band between the lowest and highest seed (the runs' ``curve.jsonl``, validation maps).

python baselines/plot_seeds.py OUT.png RUN [RUN ...]
"""

from __future__ import annotations

import json
import sys
from collections import defaultdict
from pathlib import Path

from cellular_ants_env.files import atomic_path


def main(argv: list[str] | None = None) -> int:
    args = sys.argv[1:] if argv is None else argv
    if len(args) < 2:
        print(__doc__)
        return 2
    out, runs = Path(args[0]), [Path(a) for a in args[1:]]
    curves: dict[str, list[dict[int, dict[str, float]]]] = defaultdict(list)
    for run in runs:
        meta = json.loads((run / "checkpoint.json").read_text())
        rows = [json.loads(line) for line in (run / "curve.jsonl").read_text().splitlines() if line.strip()]
        curves[meta.get("algorithm", "ppo")].append({r["steps"]: r for r in rows})
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 2, figsize=(9, 3.2))
    for algo, seeds in curves.items():
        steps = sorted(set.intersection(*(set(s) for s in seeds)))  # points every seed reached
        x = [s / 1e6 for s in steps]
        for ax, metric, label in ((axes[0], "success", "episodes all home"), (axes[1], "collisions", "refused moves")):
            values = [[seed[s][metric] for seed in seeds] for s in steps]
            mean = [sum(v) / len(v) for v in values]
            line = ax.plot(x, mean, marker="o", label=f"{algo} ({len(seeds)} seeds)")[0]
            ax.fill_between(x, [min(v) for v in values], [max(v) for v in values], alpha=0.25, color=line.get_color())
            ax.set_title(f"{label} (validation maps, mixed)", fontsize=9)
            ax.set_xlabel("agent-steps (millions)")
    axes[0].set_ylim(0, 1)
    axes[1].set_ylabel("per episode")
    axes[0].legend(fontsize=8)
    with atomic_path(out) as tmp:
        fig.savefig(tmp, dpi=110, bbox_inches="tight", format="png")
    print(f"written {out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
