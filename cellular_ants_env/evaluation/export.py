"""Episode records in marl-eval's raw-data JSON shape, for the statistics tools MARL papers use.

marl-eval (and rliable behind it) reads ``{env: {task: {algorithm: {run: {step: {...},
"absolute_metrics": {...}}}}}}``, each metric a list with one number per evaluation episode.
Here the environment is ``"cellular_ants"``, a task is a protocol suite (``paper``, ``traps``,
``webots``, ...), an algorithm is a leaderboard row (``ca_rules``, ``planner``, a learned
baseline, ``checkpoint@<hash>``), and a run is one training seed of a learned baseline
(``run_0``, ``run_1``, ... in the order of its members' names) or the single run of any other
policy. Each run holds one evaluation step, ``step_0``, whose ``step_count`` is 0 (the
records are of final policies, not a training curve), and ``absolute_metrics``, the same
lists: every numeric metric that every exported record has (marl-eval takes one list of
metrics for all tasks), episodes ordered by (scenario, seed), so runs of one task line up
episode by episode. Booleans become 0 or 1.

marl-eval's matrices for rliable hold the same runs for every algorithm: a scripted policy
has one run and a learned baseline one per training seed, so compare rows with as many runs
(the learned baselines with each other, or the scripted policies), or pass one member
(``maskable_ppo/seed0``) as a policy of its own.
"""

from __future__ import annotations

from collections import defaultdict
from typing import Any

from cellular_ants_env.evaluation.stats import label

#: The environment name of the export.
ENV_NAME = "cellular_ants"


def _numeric(value: Any) -> bool:
    return isinstance(value, (bool, int, float))


def marl_eval(records: list[dict[str, Any]], env_name: str = ENV_NAME) -> dict[str, Any]:
    """``records`` (the leaderboard's episode records) in marl-eval's JSON shape (module docstring)."""
    runs: dict[tuple[str, str], dict[tuple[str, Any], list[dict[str, Any]]]] = defaultdict(lambda: defaultdict(list))
    for r in records:
        runs[(r["suite"], label(r))][(str(r["policy"]), r.get("checkpoint"))].append(r)
    names = sorted(
        name
        for name, value in (records[0]["metrics"].items() if records else ())
        if all(_numeric(r["metrics"].get(name)) for r in records)
    )
    tasks: dict[str, dict[str, Any]] = defaultdict(dict)
    for (suite, algorithm), by_run in sorted(runs.items()):
        out: dict[str, Any] = {}
        for k, (_, episodes) in enumerate(sorted(by_run.items(), key=lambda item: (item[0][0], str(item[0][1])))):
            episodes = sorted(episodes, key=lambda e: (e["scenario"], e["seed"]))
            metrics = {name: [float(e["metrics"][name]) for e in episodes] for name in names}
            out[f"run_{k}"] = {"step_0": {"step_count": 0, **metrics}, "absolute_metrics": metrics}
        tasks[suite][algorithm] = out
    return {env_name: dict(tasks)}


#: The formats ``cellular-ants leaderboard --export`` writes.
EXPORT_FORMATS = ("marl-eval",)
