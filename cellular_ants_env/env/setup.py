"""Turning the env's arguments into a configuration and a source of scenarios (shared by the
ParallelEnv and the batched SB3 vector env)."""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from cellular_ants_env.config import EnvConfig
from cellular_ants_env.core.scenario import Scenario
from cellular_ants_env.core.world import SHAPE_FIELDS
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
    """Where an env's scenarios come from: one scenario, a family drawing training maps, or a
    mixture of those (``mix``: each episode draws one of them, uniformly, then its scenario)."""

    base: Scenario
    family: Family | None = None
    overrides: dict[str, Any] = field(default_factory=dict)
    mix: tuple[ScenarioSource, ...] = ()

    @classmethod
    def of(
        cls, scenario: str | Scenario | list[str | Scenario] | tuple[str | Scenario, ...], overrides: dict[str, Any]
    ) -> ScenarioSource:
        if isinstance(scenario, (list, tuple)):
            return cls._mixture(list(scenario), overrides)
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

    @property
    def draws(self) -> bool:
        """Whether every reset draws a new scenario (a family, or a mixture)."""
        return self.family is not None or bool(self.mix)

    @classmethod
    def _mixture(cls, entries: list[str | Scenario], overrides: dict[str, Any]) -> ScenarioSource:
        """A mixture of presets, families and scenarios that share one size, team and
        evaporation period (an env's and a batch's arrays are sized by them)."""
        if not entries:
            raise ValueError("scenario: a mixture needs at least one preset, family or scenario; got an empty list")
        parts = tuple(cls.of(entry, overrides) for entry in entries)
        first = parts[0].base
        for part, entry in zip(parts[1:], entries[1:]):
            for name in (*SHAPE_FIELDS, "evaporation_period"):
                if getattr(part.base, name) != getattr(first, name):
                    raise ValueError(
                        f"scenario: the entries of a mixture must share {', '.join(SHAPE_FIELDS)} and "
                        f"evaporation_period; {entry!r} has {name}={getattr(part.base, name)!r}, "
                        f"{entries[0]!r} has {getattr(first, name)!r}"
                    )
        return cls(first, None, dict(overrides), parts)

    def draw(self, rng: np.random.Generator) -> Scenario:
        """The next episode's scenario: a training map of the family, or the fixed scenario (of
        an entry drawn uniformly, for a mixture)."""
        if self.mix:
            return self.mix[int(rng.integers(len(self.mix)))].draw(rng)
        if self.family is None:
            return self.base
        seeds = self.family.train_seeds
        return self.apply(self.family.make(int(rng.integers(seeds.start, seeds.stop))))

    def named(self, scenario: str | Scenario) -> Scenario:
        """A scenario given by name or object, with the overrides."""
        return self.apply(scenario if isinstance(scenario, Scenario) else get_scenario(scenario))
