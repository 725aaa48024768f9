"""Turning the env's arguments into a configuration and a source of scenarios (shared by the
ParallelEnv and the batched SB3 vector env)."""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from cellular_ants_env.config import BACKENDS, EnvConfig, options_from
from cellular_ants_env.core.scenario import Scenario
from cellular_ants_env.core.world import SHAPE_FIELDS
from cellular_ants_env.scenarios import FAMILIES, Family, get_scenario

SCENARIO_OVERRIDES = ("levels", "evaporation_period", "release_interval", "max_steps")
#: The env's own options: every ``EnvConfig`` field but ``max_cycles`` and ``backend`` (arguments of their own).
CONFIG_OVERRIDES = tuple(f.name for f in dataclasses.fields(EnvConfig) if f.name not in ("max_cycles", "backend"))
#: The spelling of the physics backend's options before env v4 (``physics={...}``), still accepted.
LEGACY_OPTIONS = {"physics": "physics"}


def backend_fields(backend: str) -> tuple[str, ...]:
    """The fields of backend ``backend``'s options dataclass (each may be given as a keyword)."""
    return tuple(f.name for f in dataclasses.fields(BACKENDS[backend].options))


def parse_options(backend: str, max_cycles: int | None, overrides: dict[str, Any]) -> tuple[EnvConfig, dict[str, Any]]:
    """The ``EnvConfig`` and the scenario overrides named in ``overrides`` (validated).

    A keyword naming a field of the backend's options dataclass sets it (``kernels="numpy"``
    on the grid backend), as ``options={...}`` does; a field of another backend's options is
    an error that names that backend."""
    own = backend_fields(backend)
    known = set(SCENARIO_OVERRIDES) | set(CONFIG_OVERRIDES) | set(own) | set(LEGACY_OPTIONS)
    for name in sorted(set(overrides) - known):
        owners = [b for b in BACKENDS if name in backend_fields(b)]
        if owners:
            raise ValueError(
                f"{name} is an option of backend {owners[0]!r}; this env's backend is {backend!r}, "
                f"whose options are: {', '.join(own) or 'none'}"
            )
        allowed = SCENARIO_OVERRIDES + CONFIG_OVERRIDES + own
        raise ValueError(f"unknown option {name}; allowed: {', '.join(allowed)}")
    options = _backend_options(backend, overrides)
    config = EnvConfig(
        max_cycles=max_cycles,
        backend=backend,
        **{k: overrides[k] for k in CONFIG_OVERRIDES if k in overrides and k != "options"},
        options=options,
    )
    return config, {k: overrides[k] for k in SCENARIO_OVERRIDES if k in overrides}


def _backend_options(backend: str, overrides: dict[str, Any]) -> Any:
    """The backend options given as ``options=``, as ``physics=`` (before v4) or as keywords."""
    given = [k for k in ("options", *LEGACY_OPTIONS) if k in overrides]
    for legacy in LEGACY_OPTIONS:
        if legacy in overrides and LEGACY_OPTIONS[legacy] != backend:
            raise ValueError(
                f"{legacy} holds the options of backend {LEGACY_OPTIONS[legacy]!r}; this env's backend is "
                f"{backend!r} (its options: {', '.join(backend_fields(backend)) or 'none'})"
            )
    if len(given) > 1:
        raise ValueError(f"the backend options are given twice ({' and '.join(given)}); pass one")
    keywords = {k: overrides[k] for k in backend_fields(backend) if k in overrides}
    options = overrides[given[0]] if given else None
    if given and given[0] in LEGACY_OPTIONS:  # errors name the keyword the caller wrote
        options = options_from(given[0], options, BACKENDS[backend].options)
    if not keywords:
        return options
    if options is not None:
        raise ValueError(
            f"the backend options are given both as {given[0]}= and as keywords ({', '.join(keywords)}); pass one"
        )
    return keywords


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
            if not family.trainable:
                raise ValueError(
                    f"scenario {scenario!r}: {scenario!r} is an out-of-distribution family with no training maps "
                    f"to draw; name one of its held-out maps as '{scenario}/<seed>' "
                    f"({family.heldout_seeds.start}..{family.heldout_seeds.stop - 1})"
                )
            if not family.fixed_shape:
                raise ValueError(
                    f"scenario {scenario!r}: the maps of family {scenario!r} differ in size or team, and an env's "
                    f"size is fixed; name one map as '{scenario}/<seed>', or draw from a family of one size "
                    f"({', '.join(n for n, f in FAMILIES.items() if f.fixed_shape and f.trainable)})"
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
