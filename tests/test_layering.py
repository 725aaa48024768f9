"""Layering: core imports no simulation framework; policies import no simulation or env."""

from __future__ import annotations

import json
import subprocess
import sys

import pytest

FORBIDDEN_IN_CORE = ("pymunk", "pygame", "pettingzoo", "gymnasium", "torch", "ray")
FORBIDDEN_IN_POLICIES = (
    "cellular_ants_env.backends",
    "cellular_ants_env.env",
    "pettingzoo",
    "pymunk",
)


# The package's own __init__ registers the envs with PettingZoo (so it imports pettingzoo);
# to see what a layer itself imports, the subprocess installs an empty package object first.
PROBE = """
import importlib.util, json, sys, types
spec = importlib.util.find_spec("cellular_ants_env")
package = types.ModuleType("cellular_ants_env")
package.__path__ = list(spec.submodule_search_locations)
sys.modules["cellular_ants_env"] = package
import {module}
print(json.dumps(sorted(sys.modules)))
"""


def modules_after_import(module: str) -> set[str]:
    out = subprocess.run(
        [sys.executable, "-c", PROBE.format(module=module)], capture_output=True, text=True, check=True
    )
    return set(json.loads(out.stdout))


def test_the_probe_sees_imports() -> None:
    assert "pettingzoo" in modules_after_import("cellular_ants_env.env")


@pytest.mark.parametrize(
    "module",
    ["cellular_ants_env.core.world", "cellular_ants_env.core.observe", "cellular_ants_env.core.scenario"],
)
def test_core_imports_no_framework(module: str) -> None:
    loaded = modules_after_import(module)
    bad = sorted(m for m in loaded if m.split(".")[0] in FORBIDDEN_IN_CORE)
    assert not bad


def test_policies_import_no_simulation() -> None:
    loaded = modules_after_import("cellular_ants_env.policies")
    bad = sorted(m for m in loaded if any(m == f or m.startswith(f + ".") for f in FORBIDDEN_IN_POLICIES))
    assert not bad


def test_the_command_line_needs_no_optional_library() -> None:
    code = "import json, sys, cellular_ants_env.cli; print(json.dumps(sorted(sys.modules)))"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    loaded = {m.split(".")[0] for m in json.loads(out.stdout)}
    assert not loaded & {"scipy", "matplotlib", "torch", "stable_baselines3", "pygame", "moviepy", "imageio", "ray"}


def test_ray_is_imported_only_where_it_is_used() -> None:
    for module in (
        "cellular_ants_env.evaluation.runner",
        "cellular_ants_env.evaluation.leaderboard",
        "cellular_ants_env.evaluation.distributed",
        "cellular_ants_env.training.rllib_env",
        "cellular_ants_env.training.rllib_checkpoint",
    ):
        assert not {m.split(".")[0] for m in modules_after_import(module)} & {"ray"}


def test_physics_imports_pymunk_but_no_env_framework() -> None:
    loaded = modules_after_import("cellular_ants_env.backends.physics.sensors") | modules_after_import(
        "cellular_ants_env.backends.physics.arena"
    )
    assert "pymunk" in loaded
    bad = sorted(
        m
        for m in loaded
        if m.split(".")[0] in ("pygame", "pettingzoo", "gymnasium", "torch")
        or m.startswith(
            ("cellular_ants_env.backends.grid", "cellular_ants_env.backends.scoring", "cellular_ants_env.env")
        )
    )
    assert not bad
