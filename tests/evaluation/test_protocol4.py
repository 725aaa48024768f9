"""Protocol 4's records and tables: costs per subgroup by hand, the ratios to the planner on the
same episode, the records' new metrics, and a table that marks the centralised and the ood."""

from __future__ import annotations

from typing import Any

import pytest

from cellular_ants_env.evaluation.episode import group_costs, run_episode
from cellular_ants_env.evaluation.leaderboard import PLANNER_PAIRS, markdown_table, table_rows
from cellular_ants_env.evaluation.protocol import METRICS_ADDED_IN_4, metrics_of
from cellular_ants_env.evaluation.stats import versus


def test_group_costs_by_hand() -> None:
    # released at 25: home at 40 and 44 (15 + 19), one not home by the end at 100 (75)
    assert group_costs([40, 44, -1], release=25, steps=100) == (100, 15 + 19 + 75)
    assert group_costs([3, 5], release=0, steps=9) == (5, 8)


def record(policy: str, scenario: str, makespan: int, cost: int, suite: str = "rooms") -> dict[str, Any]:
    return {
        "protocol": "4",
        "policy": policy,
        "checkpoint": None,
        "suite": suite,
        "scenario": scenario,
        "seed": 0,
        "backend": "grid",
        "metrics": {
            "success": True,
            "collisions": 0,
            "makespan": makespan,
            "sum_of_costs": cost,
            "makespan_over_bound": makespan / 50,
            "formation_error": 0.0,
        },
    }


def test_ratios_to_the_planner_are_taken_episode_by_episode() -> None:
    records = [
        record("planner", "rooms/1", 50, 200),
        record("planner", "rooms/2", 40, 100),
        record("ca_rules", "rooms/1", 75, 300),
        record("ca_rules", "rooms/2", 80, 150),
        record("ca_rules", "rooms/3", 90, 400),  # no planner episode: no ratio
    ]
    out = {(r["policy"], r["scenario"]): r["metrics"] for r in versus(records, "planner", PLANNER_PAIRS)}
    assert out[("ca_rules", "rooms/1")]["makespan_vs_planner"] == 1.5
    assert out[("ca_rules", "rooms/2")]["makespan_vs_planner"] == 2.0
    assert out[("ca_rules", "rooms/2")]["sum_of_costs_vs_planner"] == 1.5
    assert out[("planner", "rooms/1")]["makespan_vs_planner"] == 1.0
    assert "makespan_vs_planner" not in out[("ca_rules", "rooms/3")]
    rows = table_rows(records[:4], "4")
    ca = next(r for r in rows if r["policy"] == "ca_rules")
    assert ca["makespan_vs_planner"]["mean"].value == pytest.approx(1.75)
    table = markdown_table(rows, "4")
    assert "| planner (centralised) | rooms |" in table and "makespan_vs_planner IQM" in table
    ood = markdown_table(table_rows([record("planner", "labyrinths/1", 30, 90, "labyrinths")], "4"), "4")
    assert "| labyrinths (ood) |" in ood


def test_a_protocol_4_record_carries_bounds_and_costs_per_subgroup() -> None:
    r = run_episode("planner", "bays/1000000", 0, suite="bays", protocol="4")
    m = r["metrics"]
    assert set(metrics_of("4")) <= set(m) and set(METRICS_ADDED_IN_4) <= set(m)
    assert m["success"] and m["makespan"] >= m["makespan_bound"]
    assert [g["makespan"] for g in r["groups"]] == [max(g["arrival_steps"]) for g in r["groups"]]
    assert all(g["makespan"] >= g["bound"] for g in r["groups"])
    assert m["sum_of_costs"] == sum(g["sum_of_costs"] for g in r["groups"])
    old = run_episode("planner", "bays/1000000", 0, suite="bays", protocol="3")
    assert not set(METRICS_ADDED_IN_4) & set(old["metrics"]) and "bound" not in old["groups"][0]


def test_plots_carry_the_tables_suffix(tmp_path: Any) -> None:
    """A quick or earlier-protocol run never writes over the full table's pictures (the profile included)."""
    from cellular_ants_env.evaluation.plots import write_plots

    records = [record("planner", "rooms/1", 50, 200), record("ca_rules", "rooms/1", 75, 300)]
    for r in records:
        r["metrics"]["success_rate"] = 1.0
    rows = table_rows(records, "4")
    written = write_plots(rows, records, tmp_path, suffix="_quick")
    assert sorted(p.name for p in written) == ["makespan_quick.png", "profile_quick.png", "success_quick.png"]
    assert sorted(p.name for p in tmp_path.iterdir()) == sorted(p.name for p in written)


def test_the_readme_summary_is_the_committed_table_made_from_the_csv() -> None:
    """The README shows LEADERBOARD_summary.md as it is, and that file is what the script makes
    of the committed LEADERBOARD.csv (no figure typed by hand)."""
    import csv
    import importlib.util
    from pathlib import Path

    root = Path(__file__).resolve().parents[2]
    spec = importlib.util.spec_from_file_location("leaderboard_summary", root / "benchmarks" / "leaderboard_summary.py")
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    results = root / "benchmarks" / "results"
    with open(results / "LEADERBOARD.csv", newline="") as handle:
        made = module.summary(list(csv.DictReader(handle)))
    committed = (results / "LEADERBOARD_summary.md").read_text()
    assert made == committed
    readme = (root / "README.md").read_text()
    shown = readme.split("<!-- leaderboard-summary -->\n")[1].split("<!-- /leaderboard-summary -->")[0]
    assert shown == committed
