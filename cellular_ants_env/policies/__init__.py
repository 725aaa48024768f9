"""Policies: they see observations only (never the simulation)."""

from cellular_ants_env.policies.base import BasePolicy, GreedyPolicy, Policy, RandomPolicy, ReportsRuleFamilies
from cellular_ants_env.policies.ca_rules import CARulePolicy
from cellular_ants_env.types import ACTION_OF_MOORE

__all__ = [
    "ACTION_OF_MOORE",
    "BasePolicy",
    "CARulePolicy",
    "GreedyPolicy",
    "Policy",
    "RandomPolicy",
    "ReportsRuleFamilies",
]
