"""Scenario registry: named presets and procedural families.

``get_scenario(name)`` accepts a preset name (``"paper_rect"``), ``"<family>/<seed>"`` for
map ``seed`` of a procedural family (``"rects/1000000"``), or ``"open_<H>x<W>_r<N>"`` for an
empty grid crossed by ``N`` robots (scaling measurements). ``FAMILIES`` lists the families.
"""

from __future__ import annotations

import re

from cellular_ants_env.core.scenario import Scenario
from cellular_ants_env.scenarios.presets import OPEN_GRID_PATTERN, PRESETS, open_grid
from cellular_ants_env.scenarios.procedural import FAMILIES, HELDOUT_SEEDS, TRAIN_SEEDS, Family

__all__ = ["FAMILIES", "HELDOUT_SEEDS", "PRESETS", "TRAIN_SEEDS", "Family", "get_scenario", "scenario_names"]


def scenario_names() -> list[str]:
    """Preset names, then family names (each usable as ``"<family>/<seed>"``)."""
    return [*PRESETS, *(f"{name}/<seed>" for name in FAMILIES), "open_<H>x<W>_r<N>"]


def get_scenario(name: str) -> Scenario:
    """The preset or family map called ``name``."""
    if not isinstance(name, str):
        raise ValueError(f"scenario must be a preset name, '<family>/<seed>' or a Scenario; got {name!r}")
    if name in PRESETS:
        return PRESETS[name]()
    grid = re.fullmatch(OPEN_GRID_PATTERN, name)
    if grid:
        height, width, robots = (int(v) for v in grid.groups())
        return open_grid(height, width, robots)
    family, sep, seed = name.partition("/")
    if sep and family in FAMILIES:
        if not (seed.isascii() and seed.isdigit()):  # str.isdigit also takes '²' and Arabic-Indic digits
            raise ValueError(f"scenario {name!r}: the seed after '/' must be a non-negative integer (digits 0-9)")
        return FAMILIES[family].make(int(seed))
    if name in FAMILIES:
        raise ValueError(
            f"scenario {name!r} is a family, not one map: name a map as '{name}/<seed>' "
            f"(training seeds {TRAIN_SEEDS.start}..{TRAIN_SEEDS.stop - 1}, held-out "
            f"{HELDOUT_SEEDS.start}..{HELDOUT_SEEDS.stop - 1}); the env also takes the family "
            "name itself and draws a training map at every reset"
        )
    raise ValueError(f"unknown scenario {name!r}; allowed: {', '.join(scenario_names())}")
