"""Learned baselines over several training seeds: member names, one row per baseline, and
intervals across seeds and episodes."""

from __future__ import annotations

from typing import Any

import numpy as np
import pytest

from cellular_ants_env.evaluation.leaderboard import csv_table, markdown_table
from cellular_ants_env.evaluation.registry import POLICIES, policy_names
from cellular_ants_env.evaluation.stats import aggregate, label, seed_bootstrap, wilson
from cellular_ants_env.training.shipped import LEARNED, member_checkpoint, members, row_name, shipped_checkpoint


def record(
    policy: str, scenario: str, success: float, collisions: float = 0.0, checkpoint: str | None = None
) -> dict[str, Any]:
    metrics = {
        "success": success,
        "makespan_ratio": 1.0,
        "collisions": collisions,
        "path_efficiency": 1.0,
        "formation_error": 0.0,
    }
    return {"policy": policy, "checkpoint": checkpoint, "suite": "s", "scenario": scenario, "metrics": metrics}


def test_member_names() -> None:
    assert members("ppo") == ("ppo/seed0", "ppo/seed1", "ppo/seed2")
    assert members("ca_rules") == ("ca_rules",)
    assert row_name("maskable_ppo/seed2") == "maskable_ppo"
    for name in ("ppo", "ppo/seed3", "ppo/seedx", "checkpoint:runs/seed1", "ca_rules/seed0"):
        assert row_name(name) is None
    assert member_checkpoint("ppo/seed1") == shipped_checkpoint("ppo", 1)
    assert member_checkpoint("ppo/seed1").name == "ppo_seed1.zip"
    with pytest.raises(ValueError, match="allowed: ppo/seed0, ppo/seed1"):
        member_checkpoint("ppo/seed7")
    for name, seeds in LEARNED.items():  # every member and the bare name are policies
        assert name in POLICIES and all(m in POLICIES for m in members(name))
        assert f"{name}[/seed{seeds[0]}-{seeds[-1]}]" in policy_names()
    assert "ppo/seed1" not in policy_names()


def test_labels() -> None:
    assert label({"policy": "ppo/seed1", "checkpoint": "ab" * 32}) == "ppo"
    assert label({"policy": "checkpoint:runs/seed1/x.zip", "checkpoint": "abcdef0123"}) == (
        "checkpoint:runs/seed1/x.zip@abcdef01"
    )
    assert label({"policy": "ppo/seed9", "checkpoint": None}) == "ppo/seed9"


def test_seed_bootstrap_by_hand() -> None:
    # seed A home every episode, seed B never: resampling two seeds gives AA (p = 1/4, mean 1),
    # AB or BA (1/2, 0.5), BB (1/4, 0): the 2.5th and 97.5th percentiles are 0 and 1
    runs = [[np.ones(100)], [np.zeros(100)]]
    est = seed_bootstrap(runs, "mean")
    assert (est.value, est.low, est.high) == (0.5, 0.0, 1.0)
    pooled = wilson(100, 200)  # the episodes alone would say 0.43-0.57
    assert pooled.low > 0.4 and pooled.high < 0.6
    # identical seeds: only the episodes vary; the interval matches a bootstrap of 200 episodes
    same = np.array([0.0, 1.0] * 50)
    est = seed_bootstrap([[same], [same]], "mean")
    half = 1.96 * np.sqrt(0.25 / 200)
    assert est.low == pytest.approx(0.5 - half, abs=0.03) and est.high == pytest.approx(0.5 + half, abs=0.03)
    assert seed_bootstrap([[same], [same]], "mean") == est  # seeded
    flat = seed_bootstrap([[np.full(5, 2.0)], [np.full(5, 2.0)]], "iqm")
    assert (flat.value, flat.low, flat.high) == (2.0, 2.0, 2.0)


def test_a_learned_baseline_is_one_row_over_its_seeds() -> None:
    records = [record("ppo/seed0", f"map/{i}", 1.0, checkpoint="a" * 64) for i in range(20)]
    records += [record("ppo/seed1", f"map/{i}", float(i < 10), collisions=3.0, checkpoint="b" * 64) for i in range(20)]
    records += [record("ca_rules", f"map/{i}", 1.0) for i in range(20)]
    rows = {r["policy"]: r for r in aggregate(records)}
    assert set(rows) == {"ppo", "ca_rules"}
    ppo = rows["ppo"]
    assert (ppo["episodes"], ppo["seeds"], ppo["by_seed"]) == (40, 2, [1.0, 0.5])
    success = ppo["success"]["mean"]
    pooled = wilson(30, 40)
    assert success.value == 0.75
    assert success.low <= pooled.low and success.high >= pooled.high
    assert success.low < pooled.low - 0.05  # the seeds disagree: wider than the episodes alone
    collisions = ppo["collisions"]["mean"]  # seed 0: 0, seed 1: 3 on every map
    assert collisions.value == 1.5 and (collisions.low, collisions.high) == (0.0, 3.0)
    assert rows["ca_rules"]["seeds"] == 1 and rows["ca_rules"]["by_seed"] == [1.0]
    table = markdown_table(list(rows.values()))
    assert "| ppo | s | 40 | 2 | " in table and "| 1.00 / 0.50 |" in table
    assert "| ca_rules | s | 20 | 1 | " in table
    lines = csv_table(list(rows.values())).splitlines()
    assert lines[0].split(",")[3] == "seeds" and lines[0].endswith("success_rate_by_seed")
    assert any(line.startswith("ppo,s,40,2,") and line.endswith("1.0000 0.5000") for line in lines)


def test_seeds_that_ran_different_episodes_pool_their_episodes() -> None:
    records = [record("ppo/seed0", f"map/{i}", 1.0, checkpoint="a" * 64) for i in range(10)]
    records += [record("ppo/seed1", f"map/{i}", 0.0, checkpoint="b" * 64) for i in range(5)]
    (row,) = aggregate(records)
    assert row["seeds"] == 2 and row["by_seed"] == [1.0, 0.0]
    success = row["success"]["mean"]
    pooled = wilson(10, 15)
    assert (success.low, success.high) == pytest.approx((pooled.low, pooled.high))  # no seed resampling


def test_every_seed_home_everywhere_keeps_the_wilson_interval() -> None:
    records = [record(f"ppo/seed{k}", f"map/{i}", 1.0, checkpoint=str(k) * 64) for k in range(3) for i in range(50)]
    (row,) = aggregate(records)
    success = row["success"]["mean"]  # resampling 150 successes gives [1, 1]; Wilson's 150 of 150 does not
    assert success.value == 1.0 and success.high == 1.0
    assert success.low == pytest.approx(wilson(150, 150).low) and success.low < 0.98
