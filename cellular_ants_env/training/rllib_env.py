"""The env creator RLlib's env runners call (importable on every node, unlike a script's function).

``make_env({"scenario": name, **overrides})`` is ``ParallelPettingZooEnv(parallel_env(name,
**overrides))``; ``baselines/train_rllib.py`` registers it. Ray is imported only when it runs.
"""

from __future__ import annotations

from typing import Any


def make_env(config: dict[str, Any]) -> Any:
    """RLlib's multi-agent env over ``parallel_env(config["scenario"], **the other keys)``."""
    from ray.rllib.env.wrappers.pettingzoo_env import ParallelPettingZooEnv

    import cellular_ants_env

    options = dict(config)
    return ParallelPettingZooEnv(cellular_ants_env.parallel_env(options.pop("scenario", "mixed"), **options))
