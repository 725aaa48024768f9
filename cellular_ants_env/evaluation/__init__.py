"""Evaluation: the versioned protocol, ``evaluate`` over worker processes, the episode log and
the leaderboard statistics.

A record (one per episode) holds ``protocol``, ``policy``, ``checkpoint`` (a file hash or
None), ``suite``, ``scenario``, ``seed``, ``backend``, the scenario's ``params``, ``metrics``
(the env's episode metrics plus ``makespan_ratio`` and ``communications``), per-subgroup
``groups``, library ``versions`` and the git ``commit``.
"""

from cellular_ants_env.evaluation.episode import policy_factory, run_episode
from cellular_ants_env.evaluation.log import EpisodeLog
from cellular_ants_env.evaluation.protocol import PROTOCOL_VERSION, Suite, get_suite, suites
from cellular_ants_env.evaluation.registry import POLICIES
from cellular_ants_env.evaluation.runner import evaluate

__all__ = [
    "POLICIES",
    "PROTOCOL_VERSION",
    "EpisodeLog",
    "Suite",
    "evaluate",
    "get_suite",
    "policy_factory",
    "run_episode",
    "suites",
]
