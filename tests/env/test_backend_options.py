"""Backend options: each registry entry names its options dataclass, the env's config holds the
options of its own backend, and every way of giving them is checked before anything is built."""

from __future__ import annotations

import dataclasses

import pytest

import cellular_ants_env as ca
from cellular_ants_env.config import BACKENDS, EnvConfig, GridOptions, PhysicsOptions
from cellular_ants_env.env.setup import CONFIG_OVERRIDES, SCENARIO_OVERRIDES, backend_fields


def test_every_entry_names_a_frozen_options_dataclass_with_defaults() -> None:
    for name, entry in BACKENDS.items():
        assert dataclasses.is_dataclass(entry.options)
        default = entry.options()
        with pytest.raises(dataclasses.FrozenInstanceError):
            setattr(default, dataclasses.fields(entry.options)[0].name, None)
        assert EnvConfig(backend=name).options == default


def test_an_options_field_names_one_backend_and_no_env_or_scenario_option() -> None:
    seen: dict[str, str] = {}
    for name in BACKENDS:
        for field in backend_fields(name):
            assert field not in seen, f"{field} is an option of {seen.get(field)} and {name}"
            assert field not in CONFIG_OVERRIDES + SCENARIO_OVERRIDES + ("backend", "max_cycles")
            seen[field] = name


def test_the_same_options_given_four_ways_are_equal() -> None:
    ways = [
        {"options": PhysicsOptions(cell_mm=100.0)},
        {"options": {"cell_mm": 100.0}},
        {"physics": {"cell_mm": 100.0}},
        {"cell_mm": 100.0},
    ]
    configs = [ca.parallel_env("paper_rect", backend="physics", **way).config for way in ways]
    assert all(c.options == PhysicsOptions(cell_mm=100.0) for c in configs)
    assert ca.parallel_env("paper_rect", kernels="numpy").config.options == GridOptions(kernels="numpy")


@pytest.mark.parametrize(
    ("backend", "given", "message"),
    [
        ("physics", {"kernels": "numpy"}, r"kernels is an option of backend 'grid'; this env's backend is 'physics'"),
        (
            "grid",
            {"cell_mm": 40},
            "cell_mm is an option of backend 'physics'; this env's backend is 'grid', whose options are: kernels",
        ),
        (
            "grid",
            {"physics": {"cell_mm": 40}},
            r"physics holds the options of backend 'physics'; this env's backend is 'grid'",
        ),
        (
            "grid",
            {"options": PhysicsOptions()},
            r"options: a PhysicsOptions is for another backend; backend 'grid' takes a GridOptions",
        ),
        ("grid", {"options": {"kernel": "numpy"}}, r"options: unknown field\(s\) kernel; allowed: kernels"),
        (
            "grid",
            {"options": {"kernels": "numpy"}, "kernels": "numpy"},
            r"given both as options= and as keywords \(kernels\)",
        ),
        ("physics", {"options": {}, "physics": {}}, r"given twice \(options and physics\)"),
        ("grid", {"kernel": "numpy"}, r"unknown option kernel; allowed: .*memory_budget, kernels"),
        ("grid", {"options": "numpy"}, r"options must be a GridOptions or a dict of its fields"),
    ],
)
def test_bad_options_are_refused_with_the_field_named(backend: str, given: dict[str, object], message: str) -> None:
    with pytest.raises(ValueError, match=message):
        ca.parallel_env("paper_rect", backend=backend, **given)


def test_a_backend_reads_its_options_and_no_other() -> None:
    config = EnvConfig(backend="physics", options={"dt": 0.01})
    assert config.options_of(PhysicsOptions).dt == 0.01
    with pytest.raises(TypeError, match="backend 'physics' has PhysicsOptions, not GridOptions"):
        config.options_of(GridOptions)
    with pytest.raises(ValueError, match="backend must be one of 'grid', 'physics'"):
        EnvConfig(backend="webots")
