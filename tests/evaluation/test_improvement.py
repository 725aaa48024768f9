"""The probability of improvement over the CA rules (rliable) and the performance profile."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
import pytest

pytest.importorskip("rliable")

from cellular_ants_env.evaluation.improvement import (
    improvement_table,
    interval_estimates,
    probability_of_improvement,
    score_matrices,
)
from cellular_ants_env.evaluation.plots import performance_profile
from cellular_ants_env.evaluation.stats import bootstrap


def record(policy: str, scenario: str, seed: int, score: float, suite: str = "s", checkpoint: Any = None) -> dict:
    return {
        "policy": policy,
        "checkpoint": checkpoint,
        "suite": suite,
        "scenario": scenario,
        "seed": seed,
        "metrics": {"success_rate": score},
    }


def rows(policy: str, scores: dict[str, list[float]], **kw: Any) -> list[dict]:
    return [record(policy, sc, seed, v, **kw) for sc, values in scores.items() for seed, v in enumerate(values)]


def test_golden_value_by_hand_ties_count_one_half() -> None:
    # x = {1.0, 0.5}, y = {0.5, 0.0}: of the 4 pairs, 3 wins and a tie: 3.5 / 4
    recs = rows("ca_rules", {"a": [0.5, 0.0]}) + rows("greedy", {"a": [1.0, 0.5]})
    (entry,) = probability_of_improvement(recs, reps=200)
    assert entry["policy"] == "greedy" and entry["suite"] == "s"
    assert entry["p"].value == pytest.approx(0.875)
    assert entry["tasks"] == 1 and entry["episodes"] == 2
    assert 0.0 <= entry["p"].low <= entry["p"].value <= entry["p"].high <= 1.0


def test_each_scenario_is_a_task_and_the_tasks_are_averaged() -> None:
    # a: x always ahead (1.0); b: x always behind (0.0): mean 0.5 (pooled as one task it would be 0.625)
    recs = rows("ca_rules", {"a": [0.0, 0.0], "b": [1.0, 1.0]}) + rows("greedy", {"a": [1.0, 1.0], "b": [0.5, 0.5]})
    (entry,) = probability_of_improvement(recs, reps=200)
    assert entry["tasks"] == 2
    assert entry["p"].value == pytest.approx(0.5)


def test_a_family_of_one_episode_per_map_is_one_task() -> None:
    ref = {f"map{k}": [0.0] for k in range(4)}
    x = {"map0": [1.0], "map1": [1.0], "map2": [0.0], "map3": [0.0]}
    (entry,) = probability_of_improvement(rows("ca_rules", ref) + rows("greedy", x), reps=200)
    # 8 of 16 pairs won, 8 tied: (8 + 4) / 16
    assert entry["tasks"] == 1 and entry["episodes"] == 4
    assert entry["p"].value == pytest.approx(0.75)


def test_only_the_episodes_both_ran_count() -> None:
    recs = rows("ca_rules", {"a": [0.0, 0.0, 1.0]}) + rows("greedy", {"a": [1.0, 1.0]})
    (entry,) = probability_of_improvement(recs, reps=200)
    assert entry["episodes"] == 2 and entry["p"].value == pytest.approx(1.0)


def test_training_seeds_stack() -> None:
    ref = {"a": {("a", 0): 0.1, ("a", 1): 0.2}}
    runs = {
        ("imitation/seed0", "h0"): {("a", 0): 1.0, ("a", 1): 2.0},
        ("imitation/seed1", "h1"): {("a", 0): 3.0, ("a", 1): 4.0},
    }
    matrices = score_matrices(runs, ref["a"])
    assert matrices is not None
    x, y = matrices
    np.testing.assert_array_equal(x, [[1.0], [2.0], [3.0], [4.0]])
    np.testing.assert_array_equal(y, [[0.1], [0.2]])
    assert score_matrices(runs, {("b", 0): 0.0}) is None


def test_a_learned_row_pools_its_seeds() -> None:
    recs = rows("ca_rules", {"a": [0.5, 0.5]})
    recs += rows("imitation/seed0", {"a": [1.0, 1.0]}, checkpoint="h0")
    recs += rows("imitation/seed1", {"a": [0.0, 0.0]}, checkpoint="h1")
    (entry,) = probability_of_improvement(recs, reps=200)
    assert entry["policy"] == "imitation"
    assert entry["p"].value == pytest.approx(0.5)
    assert entry["episodes"] == 2


def test_the_interval_is_seeded_and_bad_reps_are_refused() -> None:
    rng = np.random.default_rng(3)
    recs = rows("ca_rules", {"a": list(rng.random(12))}) + rows("greedy", {"a": list(rng.random(12))})
    np.random.seed(11)  # noqa: NPY002
    before = np.random.random()  # noqa: NPY002
    np.random.seed(11)  # noqa: NPY002
    first = probability_of_improvement(recs, reps=300)[0]["p"]
    assert np.random.random() == before  # noqa: NPY002 (the caller's global stream is left as it was)
    assert probability_of_improvement(recs, reps=300)[0]["p"] == first
    assert probability_of_improvement(recs, reps=300, seed=1)[0]["p"] != first
    assert first.low < first.value < first.high
    with pytest.raises(ValueError, match="reps"):
        probability_of_improvement(recs, reps=0)


def test_the_table_has_a_line_per_suite_and_a_column_per_policy() -> None:
    recs = rows("ca_rules", {"a": [0.5, 0.0]}) + rows("greedy", {"a": [1.0, 0.5]})
    recs += rows("ca_rules", {"a": [0.5, 0.0]}, suite="t")
    text = improvement_table(probability_of_improvement(recs, reps=100))
    assert "| suite | greedy |" in text
    assert "| s | 0.88 [" in text and "| t |" not in text


def test_profile_counts_the_scores_above_tau() -> None:
    profile, band = performance_profile(np.array([0.0, 0.5, 1.0, 1.0]), np.array([0.0, 0.5, 1.0]), reps=200)
    np.testing.assert_allclose(profile, [0.75, 0.5, 0.0])
    assert band.shape == (2, 3)
    assert np.all(band[0] <= profile + 1e-12) and np.all(profile <= band[1] + 1e-12)


@pytest.mark.parametrize("seed", range(4))
def test_our_stratified_bootstrap_is_rliables_statistic(seed: int) -> None:
    """The leaderboard's mean and IQM intervals (scipy, vectorised) agree with rliable's
    stratified bootstrap on random strata, within Monte Carlo error."""
    from rliable import metrics

    rng = np.random.default_rng(seed)
    n, tasks = int(rng.integers(8, 30)), int(rng.integers(1, 4))
    matrix = rng.gamma(2.0, size=(n, tasks))
    for statistic, func in (("mean", metrics.aggregate_mean), ("iqm", metrics.aggregate_iqm)):
        ours = bootstrap([matrix[:, j] for j in range(tasks)], statistic, seed=seed, resamples=4000)
        point, interval = interval_estimates({"x": matrix}, lambda s, f=func: np.array([f(s)]), 4000, seed)
        width = ours.high - ours.low
        assert ours.value == pytest.approx(float(point["x"][0]))
        assert ours.low == pytest.approx(float(interval["x"][0, 0]), abs=0.08 * width)
        assert ours.high == pytest.approx(float(interval["x"][1, 0]), abs=0.08 * width)


@pytest.mark.slow
def test_the_leaderboard_writes_the_improvement_table_when_asked(tmp_path: Path) -> None:
    from cellular_ants_env.cli import main

    out = tmp_path / "lb"
    argv = ["leaderboard", "--quick", "--protocol", "1", "--policies", "greedy", "ca_rules", "--workers", "1"]
    argv += ["--out", str(out), "--no-progress", "--no-plots"]
    assert main(argv) == 0
    assert not (out / "LEADERBOARD_v1_quick_improvement.md").exists()  # only when asked
    assert main([*argv, "--improvement"]) == 0
    text = (out / "LEADERBOARD_v1_quick_improvement.md").read_text()
    assert text.startswith("Protocol 1 (QUICK: ")
    assert "| suite | greedy |" in text and "| paper | " in text and "ca_rules |" not in text
