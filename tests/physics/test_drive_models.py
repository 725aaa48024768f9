"""``PhysicsOptions.drive``: the default dynamic drive (control bodies and joints) and the
kinematic one (the wheel speeds set the bodies' velocities; no joints)."""

from __future__ import annotations

import pytest

import cellular_ants_env as ca
from cellular_ants_env.config import DRIVES, PhysicsOptions
from cellular_ants_env.policies import CARulePolicy
from cellular_ants_env.rollout import rollout


def test_a_bad_drive_is_refused_by_name() -> None:
    with pytest.raises(ValueError, match=r"physics.drive must be one of 'dynamic', 'kinematic'"):
        PhysicsOptions(drive="wheels")
    with pytest.raises(ValueError, match=r"physics.drive"):
        ca.parallel_env("webots_rect", backend="physics", drive="fast")
    assert PhysicsOptions().drive == "dynamic" and DRIVES == ("dynamic", "kinematic")


@pytest.mark.parametrize(("drive", "joints"), [("dynamic", 2), ("kinematic", 0)])
def test_the_kinematic_drive_has_no_joints_or_control_bodies(drive: str, joints: int) -> None:
    env = ca.parallel_env("webots_rect", backend="physics", drive=drive)
    env.reset(seed=0)
    arena = env.simulation.arena  # type: ignore[attr-defined]
    inside = int(arena.in_space.sum())
    assert inside > 0
    counts = arena.counts()
    assert counts["constraints"] == joints * inside
    bodies_per_robot = 2 if joints else 1
    assert counts["bodies"] == bodies_per_robot * inside + len(arena.mover_bodies)


def test_the_kinematic_drive_brings_every_robot_home_on_webots_rect_without_contact() -> None:
    env = ca.parallel_env("webots_rect", backend="physics", drive="kinematic")
    record = rollout(env, CARulePolicy(env, seed=0), seed=0)
    assert record.metrics["success"] and record.metrics["collisions"] == 0


def test_the_kinematic_drive_is_deterministic() -> None:
    def play() -> tuple[object, ...]:
        env = ca.parallel_env("paper_dynamic", backend="physics", drive="kinematic", max_cycles=30)
        record = rollout(env, CARulePolicy(env, seed=3), seed=3)
        return tuple(sorted(record.metrics.items())), tuple(env.simulation.arena.read()[:, :3].ravel().tolist())  # type: ignore[attr-defined]

    assert play() == play()
