"""The additions to the chapter's rules are declared whole (``rules.DECLARED``): the policy's
parameters, memory and the addition names all come from those declarations."""

from __future__ import annotations

import inspect
from dataclasses import fields

import pytest

import cellular_ants_env as ca
from cellular_ants_env.policies import ca_rules
from cellular_ants_env.policies.ca_rules import CARulePolicy, Memory
from cellular_ants_env.policies.rules import (
    ADDITIONS,
    DECLARED,
    MEMORY,
    NEEDS,
    PAPER_PARAMETERS,
    PARAMETERS,
    STAGES,
)


def test_the_declarations_are_whole() -> None:
    assert list(ADDITIONS) == [a.name for a in DECLARED]
    names = [p.name for p in PAPER_PARAMETERS] + [p.name for a in DECLARED for p in a.parameters]
    assert len(names) == len(set(names)) == len(PARAMETERS)  # every parameter belongs to one declaration
    for addition in DECLARED:
        assert addition.stage in STAGES, addition.name
        assert set(addition.needs) <= set(ADDITIONS) - {addition.name}, addition.name
        assert set(addition.memory) <= {f.name for f in fields(Memory)}, addition.name
        for parameter in addition.parameters:
            assert parameter.check(parameter.default) == parameter.default
    assert NEEDS == {"mover_wait": ("look_twice",)}


def test_the_memory_is_the_declared_memory() -> None:
    assert {f.name for f in fields(Memory)} == set(MEMORY)


def test_every_declared_addition_is_read_by_a_stage() -> None:
    source = inspect.getsource(ca_rules)
    for name in ADDITIONS:
        assert f'"{name}" in self.additions' in source, f"{name} is declared but no stage reads it"


def test_parameters_come_from_the_declarations() -> None:
    env = ca.parallel_env("paper_rect")
    policy = CARulePolicy(env)
    assert policy.parameters == {name: p.default for name, p in PARAMETERS.items()}
    assert CARulePolicy(env, turn_growth=2, alpha=0.5).parameters["turn_growth"] == 2
    with pytest.raises(ValueError, match="unknown parameter.*teleport.*allowed: alpha, beta, wait_margin"):
        CARulePolicy(env, teleport=3)
    for name, p in PARAMETERS.items():
        with pytest.raises(ValueError, match=name):
            CARulePolicy(env, **{name: p.minimum - 1})
        if p.maximum is not None:
            with pytest.raises(ValueError, match=name):
                CARulePolicy(env, **{name: p.maximum + 1})
        if p.integer:
            with pytest.raises(ValueError, match=f"{name} must be an integer"):
                CARulePolicy(env, **{name: p.default + 0.5})
