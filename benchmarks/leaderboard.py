"""The leaderboard on the evaluation protocol: ``python benchmarks/leaderboard.py [--quick]``.

Evaluates random, greedy, the CA rules, the planners and the shipped learned baselines over their seeds (or
the ``--policies`` / ``--checkpoint`` given) and writes ``benchmarks/results/episodes.jsonl``,
``LEADERBOARD.md``, ``LEADERBOARD.csv`` and the plots; the same as ``cellular-ants
leaderboard``, whose options it takes.
"""

from __future__ import annotations

import sys
from pathlib import Path

from cellular_ants_env.cli import main

RESULTS = Path(__file__).resolve().parent / "results"

if __name__ == "__main__":
    argv = sys.argv[1:]
    if "--out" not in argv:
        argv += ["--out", str(RESULTS)]
    sys.exit(main(["leaderboard", *argv]))
