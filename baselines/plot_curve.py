"""Plot a training run's learning curve (its evaluations on validation maps) to a PNG.

python baselines/plot_curve.py baselines/runs/ppo_seed0/curve.jsonl benchmarks/results/ppo_curve.png
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

from cellular_ants_env.files import atomic_path


def main(argv: list[str] | None = None) -> int:
    args = sys.argv[1:] if argv is None else argv
    if len(args) != 2:
        print(__doc__)
        return 2
    rows = [json.loads(line) for line in Path(args[0]).read_text().splitlines() if line.strip()]
    if not rows:
        raise SystemExit(f"{args[0]} holds no evaluations")
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    steps = [r["steps"] / 1e6 for r in rows]
    fig, ax = plt.subplots(figsize=(5, 3.2))
    ax.plot(steps, [r["robots_home"] for r in rows], marker="o", label="robots home (share)")
    ax.plot(steps, [r["success"] for r in rows], marker="s", label="episodes with every robot home")
    ax.set_xlabel("agent-steps (millions)")
    ax.set_ylim(0, 1)
    ax.set_title(f"{Path(args[0]).parent.name or 'run'}: validation maps (deterministic policy)")
    ax.legend(fontsize=8)
    with atomic_path(args[1]) as tmp:
        fig.savefig(tmp, dpi=110, bbox_inches="tight", format="png")
    print(f"written {args[1]}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
