"""Learning curves on validation maps (a family's seeds 2,000,000 and up, in no evaluation suite)."""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np


def validation_scores(family: str, maps: int, make_policy: Callable[[Any], Any]) -> dict[str, float]:
    """The policy ``make_policy(env)`` on the family's first ``maps`` validation maps (seed 0):
    the share of episodes with every robot home, the robots home and the collisions, means."""
    import cellular_ants_env
    from cellular_ants_env.rollout import rollout
    from cellular_ants_env.scenarios import FAMILIES

    metrics = []
    for seed in FAMILIES[family].validation_seeds[:maps]:
        env = cellular_ants_env.parallel_env(f"{family}/{seed}")
        metrics.append(rollout(env, make_policy(env), 0).metrics)
    return {
        "success": float(np.mean([m["success"] for m in metrics])),
        "robots_home": float(np.mean([m["success_rate"] for m in metrics])),
        "collisions": float(np.mean([m["collisions"] for m in metrics])),
    }
