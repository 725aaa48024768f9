"""Plot a training run's learning curve (its evaluations on validation maps) to a PNG.

python baselines/plot_curve.py baselines/runs/ppo_seed0/curve.jsonl benchmarks/results/ppo_curve.png

A PPO run's curve is drawn against agent-steps, an imitation run's (``train_imitation.py``,
which draws its own ``curve.png`` after every round) against the samples trained on.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path
from typing import Any

from cellular_ants_env.files import atomic_path


def draw(rows: list[dict[str, Any]], out: Path, title: str) -> None:
    """The curve of ``rows`` (a run's ``curve.jsonl`` entries) to the PNG ``out``, replaced
    atomically: against agent-steps (``"steps"``, PPO) or the samples trained on (imitation)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    by_steps = "steps" in rows[0]
    x = [r["steps" if by_steps else "samples"] / 1e6 for r in rows]
    fig, ax = plt.subplots(figsize=(5, 3.2))
    ax.plot(x, [r["robots_home"] for r in rows], marker="o", label="robots home (share)")
    ax.plot(x, [r["success"] for r in rows], marker="s", label="episodes with every robot home")
    ax.set_xlabel("agent-steps (millions)" if by_steps else "samples trained on (millions), a point per round")
    ax.set_ylim(0, 1)
    ax.set_title(f"{title}: validation maps (deterministic policy)")
    ax.legend(fontsize=8)
    with atomic_path(out) as tmp:
        fig.savefig(tmp, dpi=110, bbox_inches="tight", format="png")
    plt.close(fig)


def main(argv: list[str] | None = None) -> int:
    args = sys.argv[1:] if argv is None else argv
    if len(args) != 2:
        print(__doc__)
        return 2
    rows = [json.loads(line) for line in Path(args[0]).read_text().splitlines() if line.strip()]
    if not rows:
        raise SystemExit(f"{args[0]} holds no evaluations")
    draw(rows, Path(args[1]), Path(args[0]).parent.name or "run")
    print(f"written {args[1]}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
