"""Demo: ``python -m cellular_ants_env [--scenario NAME] [--policy NAME] [--seed N] [--json F]``.

Runs one episode of the paper's rectangle scenario (by default) with the CA-rule policy, prints
the final grid, the episode's metrics and each subgroup's arrivals and communications, and
optionally writes them as JSON.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import cellular_ants_env
from cellular_ants_env.cli import print_record
from cellular_ants_env.evaluation.registry import POLICIES
from cellular_ants_env.files import write_text
from cellular_ants_env.rollout import EpisodeRecord, rollout


def run_episode(scenario: str, policy_name: str, seed: int) -> tuple[EpisodeRecord, str]:
    """One episode; returns its record and the final text render."""
    env = cellular_ants_env.parallel_env(scenario, render_mode="ansi")
    record = rollout(env, POLICIES[policy_name](env, seed=seed), seed)
    frame = env.render()
    assert isinstance(frame, str)
    return record, frame


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m cellular_ants_env", description=__doc__)
    parser.add_argument("--scenario", default="paper_rect", help="preset or '<family>/<seed>' (default paper_rect)")
    parser.add_argument("--policy", default="ca_rules", choices=sorted(POLICIES), help="policy (default ca_rules)")
    parser.add_argument("--seed", type=int, default=0, help="seed (default 0)")
    parser.add_argument("--json", type=Path, default=None, help="also write the metrics to this JSON file")
    args = parser.parse_args(argv)
    try:
        record, frame = run_episode(args.scenario, args.policy, args.seed)
    except ValueError as err:
        parser.error(str(err))
    print(f"scenario {args.scenario}, policy {args.policy}, seed {args.seed}: final grid")
    print(frame)
    print_record(record)
    if args.json is not None:
        payload = {"scenario": args.scenario, "policy": args.policy, "seed": args.seed, "metrics": record.metrics}
        payload["groups"] = record.as_dict()["groups"]
        write_text(args.json, json.dumps(payload, indent=2, sort_keys=True))
        print(f"metrics written to {args.json}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
