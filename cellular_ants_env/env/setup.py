"""Turning the env's arguments into a configuration and a source of scenarios (shared by the
ParallelEnv and the batched SB3 vector env)."""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from cellular_ants_env.config import EnvConfig
from cellular_ants_env.core.scenario import Scenario
from cellular_ants_env.scenarios import FAMILIES, Family, get_scenario

SCENARIO_OVERRIDES = ("levels", "evaporation_period", "release_interval", "max_steps")
#: The env's own options: every ``EnvConfig`` field but ``max_cycles`` (an argument of its own).
CONFIG_OVERRIDES = tuple(f.name for f in dataclasses.fields(EnvConfig) if f.name != "max_cycles")


def parse_options(max_cycles: int | None, overrides: dict[str, Any]) -> tuple[EnvConfig, dict[str, Any]]:
    """The ``EnvConfig`` and the scenario overrides named in ``overrides`` (validated)."""
    unknown = sorted(set(overrides) - set(SCENARIO_OVERRIDES) - set(CONFIG_OVERRIDES))
    if unknown:
        raise ValueError(
            f"unknown option(s) {', '.join(unknown)}; allowed: {', '.join(SCENARIO_OVERRIDES + CONFIG_OVERRIDES)}"
        )
    config = EnvConfig(max_cycles=max_cycles, **{k: overrides[k] for k in CONFIG_OVERRIDES if k in overrides})
    return config, {k: overrides[k] for k in SCENARIO_OVERRIDES if k in overrides}


@dataclass
class ScenarioSource:
    """Where an env's scenarios come from: one scenario, or a family drawing training maps."""

    base: Scenario
    family: Family | None = None
    overrides: dict[str, Any] = field(default_factory=dict)

    @classmethod
    def of(cls, scenario: str | Scenario, overrides: dict[str, Any]) -> ScenarioSource:
        family = FAMILIES[scenario] if isinstance(scenario, str) and scenario in FAMILIES else None
        if family is not None:
            if not family.fixed_shape:
                raise ValueError(
                    f"scenario {scenario!r}: the maps of family {scenario!r} differ in size or team, and an env's "
                    f"size is fixed; name one map as '{scenario}/<seed>', or draw from a family of one size "
                    f"({', '.join(n for n, f in FAMILIES.items() if f.fixed_shape)})"
                )
            base = family.make(family.train_seeds.start)
        elif isinstance(scenario, Scenario):
            base = scenario
        else:
            base = get_scenario(scenario)
        source = cls(base, family, dict(overrides))
        source.base = source.apply(base)
        return source

    def apply(self, scenario: Scenario) -> Scenario:
        """``scenario`` with the overrides (re-validated)."""
        return dataclasses.replace(scenario, **self.overrides) if self.overrides else scenario

    def draw(self, rng: np.random.Generator) -> Scenario:
        """The next episode's scenario: a training map of the family, or the fixed scenario."""
        if self.family is None:
            return self.base
        seeds = self.family.train_seeds
        return self.apply(self.family.make(int(rng.integers(seeds.start, seeds.stop))))

    def named(self, scenario: str | Scenario) -> Scenario:
        """A scenario given by name or object, with the overrides."""
        return self.apply(scenario if isinstance(scenario, Scenario) else get_scenario(scenario))
