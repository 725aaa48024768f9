"""A scripted policy's revision (``evaluation.registry.REVISIONS``) names the episodes it plays:
change them and the revision must change too, so the leaderboard plays them again instead of
ranking the old rules' records under the new rules' name."""

from __future__ import annotations

import hashlib
import json
from pathlib import Path
from typing import Any

import pytest

import cellular_ants_env as ca
from cellular_ants_env.evaluation import leaderboard, registry
from cellular_ants_env.evaluation.log import EpisodeLog
from cellular_ants_env.evaluation.protocol import Suite
from cellular_ants_env.evaluation.registry import POLICIES, REVISIONS, revision
from cellular_ants_env.policies import CARulePolicy
from cellular_ants_env.training.shipped import LEARNED, row_name

#: Maps where the rules of every revision so far play differently: a training map of bays
#: (``leave_nearer``, 0.12) and one of mazes (``wait_on_line``, 0.12; ``level_arrival``, 0.13),
#: and a paper preset.
MAPS = ("paper_rect", "bays/1", "mazes/1")
#: The digest of the episodes each scripted policy plays on ``MAPS`` (seed 0), by revision.
#: A new revision adds a line; it never rewrites one.
DIGESTS: dict[tuple[str, str | None], str] = {
    ("random", None): "6ae8cc06d301d413dc88a77d9c5c174954c962f6b8af6036116f9a39641f8639",
    ("greedy", None): "3993a0226984a8cb2efe12eb4ea970b1f581c5f0ef7c0abb68429e5b5dbc9ce5",
    ("ca_rules", "0.12"): "f8f9a210881d7987a0b0bae8a127f074ffc001952e23b01e0d90319839ffa6cf",
    ("ca_rules", "0.13"): "7ea2c3469021ae9e2c31465d0c5072076e404bab36d8f97ce353779182cfdd80",
    ("ca_rules_paper", None): "a9b9546f6b135a7f429b8fa325f20346628d364fcc6021ff644ea800084cebe6",
    ("pibt", None): "588e40c5c5f43cca836bb27b87da3a17669d66e04eb4ea259f31cf6a70e34868",
    ("planner", None): "3f4d03f7f390a95fad150a8baec1c5fa784acb7b2882d23d4f441809dcf79ee0",
}
SCRIPTED = tuple(name for name in POLICIES if name not in LEARNED and row_name(name) is None)


def episodes_digest(make: Any) -> str:
    """SHA-256 of every step's joint action on ``MAPS`` (seed 0) of the policy ``make(env, seed)``."""
    digest = hashlib.sha256()
    for scenario in MAPS:
        env = ca.parallel_env(scenario)
        policy = make(env, seed=0)
        obs, _ = env.reset(seed=0)
        policy.reset()
        while env.agents:
            actions = {a: int(v) for a, v in policy.act(obs).items()}
            digest.update(json.dumps(actions, sort_keys=True).encode())
            obs, *_ = env.step(actions)
    return digest.hexdigest()


def test_every_scripted_policy_has_a_digest_of_its_current_revision() -> None:
    assert set(SCRIPTED) == {name for name, _ in DIGESTS}
    assert all((name, revision(name)) in DIGESTS for name in SCRIPTED)
    assert set(REVISIONS) <= set(SCRIPTED)  # a learned policy is known by its checkpoint's hash


@pytest.mark.parametrize("name", SCRIPTED)
def test_a_policy_that_plays_other_episodes_has_a_new_revision(name: str) -> None:
    key = (name, revision(name))
    assert key in DIGESTS, f"{name} is at revision {revision(name)!r}: add the digest of its episodes to DIGESTS"
    assert episodes_digest(POLICIES[name]) == DIGESTS[key], (
        f"{name} plays other episodes than at revision {revision(name)!r}: give it a new revision in "
        "evaluation.registry.REVISIONS (the leaderboard then plays its episodes again) and add the new digest"
    )


def test_the_maps_tell_the_ca_rules_revisions_apart() -> None:
    # each revision's rules are the current ones without the additions made since
    def older(*without: str) -> str:
        return episodes_digest(lambda env, seed: CARulePolicy(env, seed=seed, without=without))

    assert older("level_arrival") == DIGESTS[("ca_rules", "0.12")]
    assert older("leave_nearer", "wait_on_line", "level_arrival") != DIGESTS[("ca_rules", "0.12")]
    assert len(set(DIGESTS.values())) == len(DIGESTS)


def test_the_leaderboard_plays_a_revised_policy_again_and_ranks_only_its_new_records(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    suite = Suite("paper", (("paper_rect", 0), ("paper_ellipse", 0)))
    monkeypatch.setattr(leaderboard, "suites", lambda quick, version: [suite])

    def run() -> list[dict[str, Any]]:
        return leaderboard.run_leaderboard(tmp_path, ("greedy",), version="3", progress=False, plots=False)

    log = tmp_path / "episodes.jsonl"
    first = run()
    assert [r["revision"] for r in EpisodeLog(log).records] == [None, None]
    assert run() == first  # the same revision: nothing is played again
    assert len(EpisodeLog(log).records) == 2
    monkeypatch.setitem(registry.REVISIONS, "greedy", "2")
    stale = [json.loads(line) for line in log.read_text().splitlines()]
    for record in stale:  # what the old rules played, as if the new ones had played it otherwise
        record["metrics"]["success"] = False
    log.write_text("".join(json.dumps(r, sort_keys=True) + "\n" for r in stale))
    rows = run()
    records = EpisodeLog(log).records
    assert [r["revision"] for r in records] == [None, None, "2", "2"]  # nothing lost, both played again
    assert rows == first  # the table of the new records alone: the same episodes, played again
