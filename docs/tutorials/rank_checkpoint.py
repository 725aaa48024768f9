"""Rank a policy on the protocol's episodes.

`evaluate` plays a policy (a built-in name, a shipped learned baseline, or `checkpoint:PATH`
for your own SB3 zip) on episodes of the evaluation protocol and returns one record per
episode; the leaderboard aggregates such records with Wilson intervals and bootstrap IQMs.
Here the shipped imitation baseline (seed 0) and the CA rules on the first ten held-out maps
of the `corridors` family.
"""

from cellular_ants_env.evaluation.protocol import suites
from cellular_ants_env.evaluation.runner import evaluate

corridors = next(s for s in suites(quick=False) if s.name == "corridors")
episodes = list(corridors.episodes[:10])
for policy in ("ca_rules", "imitation/seed0"):
    records = evaluate(policy, [], episodes=episodes, suite="corridors", progress=False)
    home = sum(r["metrics"]["success"] for r in records)
    refused = sum(r["metrics"]["collisions"] for r in records) / len(records)
    print(f"{policy:16s} all home in {home:2d} of {len(records)} maps, {refused:.1f} refused moves an episode")
