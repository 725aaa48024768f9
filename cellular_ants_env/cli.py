"""The ``cellular-ants`` command line: ``demo``, ``evaluate``, ``leaderboard``, ``bench``, ``render``, ``replay``.

Run ``cellular-ants COMMAND --help`` for each command's options.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path
from typing import Any, NoReturn

import numpy as np

import cellular_ants_env
from cellular_ants_env.backends import BACKEND_NAMES
from cellular_ants_env.config import INFO_MODES
from cellular_ants_env.evaluation.episode import CHECKPOINT_PREFIX, file_hash, policy_factory
from cellular_ants_env.evaluation.protocol import (
    PROTOCOL_VERSION,
    PROTOCOL_VERSIONS,
    REFERENCE_PLANNER,
    get_suite,
    suite_names,
)
from cellular_ants_env.evaluation.registry import POLICIES, policy_names, revision
from cellular_ants_env.evaluation.runner import DEFAULT_POLICIES, LEARNED_LEFT_OUT, evaluate


def record_frames(scenario: str, policy: str, seed: int, backend: str = "grid") -> tuple[list[np.ndarray], Any]:
    """Play one episode, keeping a frame per step; returns the frames and the rollout record."""
    from cellular_ants_env.rollout import rollout

    env = cellular_ants_env.parallel_env(scenario, backend=backend, render_mode="rgb_array")
    frames: list[np.ndarray] = []

    def draw(env: Any) -> None:
        frame = env.render()
        assert isinstance(frame, np.ndarray)
        frames.append(frame)

    record = rollout(env, policy_factory(policy)(env, seed=seed), seed, on_step=draw)
    return frames, record


def cmd_demo(args: argparse.Namespace) -> int:
    frames, record = record_frames(args.scenario, args.policy, args.seed, args.backend)
    print(f"{args.scenario} with {args.policy}, seed {args.seed}, {args.backend} backend")
    print_record(record)
    if not args.no_gif:
        from cellular_ants_env.render.video import save_animation

        path = save_animation(args.gif, frames, fps=args.fps)
        print(f"animation: {path} ({len(frames)} frames)")
    return 0


def print_record(record: Any) -> None:
    """An episode's metrics table and each subgroup's arrivals and communications."""
    metrics = record.metrics
    width = max(len(k) for k in metrics)
    print(f"  {'metric':<{width}}  value")
    for key in [
        *cellular_ants_env.EPISODE_METRICS,
        *(k for k in metrics if k not in cellular_ants_env.EPISODE_METRICS),
    ]:
        value = metrics[key]
        shown = f"{value:.3f}" if isinstance(value, float) else str(value)
        print(f"  {key:<{width}}  {shown}")
    for g, group in enumerate(record.groups):
        print(
            f"  subgroup {g}: arrivals {group.arrival_steps}, together {group.arrived_together}, "
            f"communications {group.communications}, moves onto pheromone {group.trail_share:.0%}"
        )


#: ``--ray`` given without an address: start Ray on this machine.
LOCAL_RAY = "local"


def add_ray_option(parser: argparse.ArgumentParser) -> None:
    """``--ray [ADDRESS]`` of ``evaluate`` and ``leaderboard``."""
    parser.add_argument(
        "--ray",
        nargs="?",
        const=LOCAL_RAY,
        default=None,
        metavar="ADDRESS",
        help="run the episodes as Ray tasks: no value starts Ray on this machine, 'auto' or an address "
        "joins a running cluster; --workers is then the number of Ray workers",
    )


def ray_options(args: argparse.Namespace) -> dict[str, Any]:
    """``executor`` and ``ray_address`` of ``evaluate`` from ``--ray [ADDRESS]``."""
    if args.ray is None:
        return {}
    return {"executor": "ray", "ray_address": None if args.ray == LOCAL_RAY else args.ray}


def cmd_evaluate(args: argparse.Namespace) -> int:
    policy, checkpoint = args.policy, None
    if args.checkpoint is not None:
        policy = f"{CHECKPOINT_PREFIX}{args.checkpoint}"
    policy_factory(policy)  # a bad name or checkpoint fails before anything runs or is written
    if args.checkpoint is not None:
        checkpoint = file_hash(args.checkpoint)  # a file read whole once it is known to be a checkpoint
    scenario_only = [f"--{name}" for name in ("seed", "episodes", "backend") if getattr(args, name) is not None]
    if args.scenario:
        cellular_ants_env.get_scenario(args.scenario)  # a bad name fails before the log is opened
        first = args.seed or 0
        episodes = [(args.scenario, seed) for seed in range(first, first + (args.episodes or 10))]
        suite, backend = None, args.backend or "grid"
    elif scenario_only:
        raise ValueError(f"{', '.join(scenario_only)}: only with --scenario (a suite fixes its own episodes)")
    else:
        chosen = get_suite(args.suite, quick=args.quick)
        episodes, suite, backend = list(chosen.episodes), chosen.name, chosen.backend
    on_record = None
    log = None
    if args.out is not None:
        from cellular_ants_env.evaluation.log import EpisodeLog

        log = EpisodeLog(args.out)
        on_record = log.append
    records = evaluate(
        policy,
        [],
        episodes=episodes,
        backend=backend,
        workers=args.workers,
        **ray_options(args),
        suite=suite,
        checkpoint=checkpoint,
        progress=not args.no_progress,
        on_record=on_record,
    )
    success = np.mean([r["metrics"]["success"] for r in records])
    collisions = sum(r["metrics"]["collisions"] for r in records)
    ratio = np.median([r["metrics"]["makespan_ratio"] for r in records])
    print(
        f"{policy}: {len(records)} episodes, success {success:.3f}, collisions {collisions}, "
        f"median makespan / lower bound {ratio:.2f}"
    )
    if log is not None:
        log.close()
        print(f"records appended to {args.out}")
    return 0


def cmd_leaderboard(args: argparse.Namespace) -> int:
    from cellular_ants_env.evaluation.leaderboard import run_leaderboard, table_stem

    default = args.policies == list(DEFAULT_POLICIES)
    chosen = "the default" if default else "chosen with --policies"
    if default and LEARNED_LEFT_OUT is not None:
        chosen += f"; {LEARNED_LEFT_OUT}"
    line = f"policies: {' '.join(args.policies)} ({chosen}); output: {args.out}"
    if args.protocol >= "4" and REFERENCE_PLANNER not in args.policies:
        line += f"; {REFERENCE_PLANNER} added (protocol {args.protocol} compares every policy with it)"
    start = time.perf_counter()
    run_leaderboard(
        args.out,
        tuple(args.policies),
        tuple(args.checkpoint),
        quick=args.quick,
        workers=args.workers,
        progress=not args.no_progress,
        plots=not args.no_plots,
        version=args.protocol,
        announce=lambda: print(line, file=sys.stderr, flush=True),
        export=None if args.export is None else (args.export[0], Path(args.export[1])),
        improvement=args.improvement,
        **ray_options(args),
    )
    print((Path(args.out) / f"{table_stem(args.quick, args.protocol)}.md").read_text())
    print(f"written to {args.out} in {time.perf_counter() - start:.1f} s")
    return 0


def cmd_bench(args: argparse.Namespace) -> int:
    from cellular_ants_env.speed import api_seconds_per_step

    robots = cellular_ants_env.get_scenario(args.scenario).n_robots
    print(f"timing {args.steps:,} steps of {args.scenario} ({robots} robots) ...", file=sys.stderr, flush=True)
    started = time.perf_counter()
    shown = [started]

    def progress(done: int) -> None:  # a line every 5 s at most, on stderr
        now = time.perf_counter()
        if now - shown[0] >= 5.0:
            shown[0] = now
            print(f"  {done:,} / {args.steps:,} steps, {now - started:.0f} s", file=sys.stderr, flush=True)

    per_step = api_seconds_per_step(args.scenario, args.steps, args.seed, progress=progress, infos=args.infos)
    print(
        f"{args.scenario}: {1 / per_step:,.0f} env-steps/s, {robots / per_step:,.0f} "
        f"agent-steps/s ({robots} robots, random actions, ParallelEnv API, infos={args.infos}); "
        "the full table: python benchmarks/throughput.py"
    )
    return 0


def cmd_render(args: argparse.Namespace) -> int:
    from cellular_ants_env.render.video import check_writer, save_animation

    check_writer(args.out)  # a missing writer fails before the episode is played

    scenario, policy, seed, backend = args.scenario, args.policy or "ca_rules", args.seed, args.backend
    if args.episode is not None:
        scenario, logged, seed, backend = logged_episode(args.episode, args.index)
        if args.policy is None:
            policy = logged
    frames, record = record_frames(scenario, policy, seed, backend)
    path = save_animation(args.out, frames, fps=args.fps)
    success = record.metrics["success"]
    print(f"{scenario} with {policy}, seed {seed}: {len(frames)} frames -> {path} (success {success})")
    return 0


def cmd_replay(args: argparse.Namespace) -> int:
    from cellular_ants_env.rollout import replay_episode

    if Path(args.out).suffix.lower() not in (".html", ".htm"):
        raise ValueError(f"--out {str(args.out)!r}: a replay is an .html file")
    scenario, policy, seed, backend = args.scenario, args.policy or "ca_rules", args.seed, args.backend
    logged: dict[str, Any] | None = None
    if args.log is not None:
        logged = logged_record(args.log, args.index)
        scenario, named, seed, backend = episode_of(logged, args.log, args.index)
        if args.policy is None:
            policy = named
    env = cellular_ants_env.parallel_env(scenario, backend=backend)
    title = f"{scenario}, {policy}, seed {seed} ({backend})"
    recorder, record = replay_episode(env, policy_factory(policy)(env, seed=seed), seed, title)
    path = recorder.save(args.out, record.metrics)
    print(f"{scenario} with {policy}, seed {seed}: {recorder.frames} frames -> {path} ({path.stat().st_size:,} bytes)")
    if logged is not None and isinstance(logged.get("metrics"), dict):
        differ = sorted(k for k, v in logged["metrics"].items() if k in record.metrics and record.metrics[k] != v)
        if differ:
            was, now = logged.get("revision"), revision(policy)
            why = (
                f" (the record is of revision {was} of {policy}; it is at {now} now)"
                if policy == named and was != now
                else ""
            )
            print(
                f"warning: the replayed episode differs from the logged one in {', '.join(differ)}{why}",
                file=sys.stderr,
            )
        else:
            print("the replayed episode has the logged metrics")
    return 0


def logged_record(log: Path, index: int) -> Any:
    """Record ``index`` of a JSON-lines log (plain, or packed as ``<log>.xz`` alone), parsed."""
    from cellular_ants_env.evaluation.log import open_text, packed

    if not (Path(log).is_file() or (not Path(log).exists() and packed(log).is_file())):
        raise ValueError(f"episode log {str(log)!r} is not a regular file")
    if index < 0:
        raise ValueError(f"--index must be 0 or more, got {index}")
    count = 0
    with open_text(log) as handle:
        for line in handle:
            if not line.strip():
                continue
            if count == index:
                try:
                    return json.loads(line)
                except json.JSONDecodeError as err:
                    raise ValueError(f"{log}: record {index} is not JSON ({err.msg})") from None
            count += 1
    raise ValueError(f"--index must be in 0..{count - 1} for {log}, got {index}")


def logged_episode(log: Path, index: int) -> tuple[str, str, int, str]:
    """``(scenario, policy, seed, backend)`` of record ``index`` of a JSON-lines episode log."""
    return episode_of(logged_record(log, index), log, index)


def episode_of(record: Any, log: Path, index: int) -> tuple[str, str, int, str]:
    """``(scenario, policy, seed, backend)`` of ``record`` (record ``index`` of ``log``), checked.

    A log is data from anyone: a record may name only a built-in policy (``POLICIES``), and
    nothing in it is imported; any other policy must be given on the command line."""
    fields = {"scenario": str, "policy": str, "seed": int}
    if not isinstance(record, dict) or any(not isinstance(record.get(k), t) for k, t in fields.items()):
        raise ValueError(f"{log}: record {index} needs scenario (text), policy (text) and seed (integer)")
    policy = record["policy"]
    if policy not in POLICIES:
        raise ValueError(
            f"{log}: record {index} names policy {policy!r}, which is not a built-in policy "
            f"({', '.join(POLICIES)}); a 'package.module:factory' policy runs only when you give it with --policy"
        )
    backend = record.get("backend", "grid")
    if backend not in BACKEND_NAMES:
        raise ValueError(f"{log}: record {index} names backend {backend!r}; allowed: {', '.join(BACKEND_NAMES)}")
    return record["scenario"], policy, record["seed"], backend


def positive_int(text: str) -> int:
    """An argparse type: an integer >= 1."""
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"must be an integer >= 1, got {text!r}") from None
    if value < 1:
        raise argparse.ArgumentTypeError(f"must be an integer >= 1, got {value}")
    return value


def animation_path(text: str) -> Path:
    """An argparse type: a path the animation writer takes (checked before any episode runs)."""
    from cellular_ants_env.render.video import FORMATS

    path = Path(text)
    if path.suffix.lower() not in FORMATS:
        raise argparse.ArgumentTypeError(f"must end in one of {', '.join(FORMATS)}, got {text!r}")
    return path


class OneLineParser(argparse.ArgumentParser):
    """Expected errors are one line on stderr and exit status 2 (no usage dump, no traceback)."""

    def error(self, message: str) -> NoReturn:
        self.exit(2, f"{self.prog}: error: {message} (see {self.prog} --help)\n")


def build_parser() -> argparse.ArgumentParser:
    parser = OneLineParser(prog="cellular-ants", description=__doc__)
    sub = parser.add_subparsers(dest="command", required=True)
    policies = f"{policy_names()}, 'checkpoint:PATH' or 'package.module:factory'"
    _add_demo(sub, policies)
    _add_evaluate(sub, policies)
    _add_leaderboard(sub, policies)
    _add_bench(sub)
    _add_render(sub, policies)
    _add_replay(sub, policies)
    return parser


def _add_demo(sub: Any, policies: str) -> None:
    demo = sub.add_parser(
        "demo", help="run the paper's rectangle scenario with the CA rules, print metrics, write a GIF"
    )
    demo.add_argument("--scenario", default="paper_rect", help="scenario (default paper_rect)")
    demo.add_argument("--policy", default="ca_rules", help=f"policy: {policies} (default ca_rules)")
    demo.add_argument("--seed", type=int, default=0, help="seed (default 0)")
    demo.add_argument("--backend", choices=BACKEND_NAMES, default="grid", help="backend (default grid)")
    demo.add_argument(
        "--gif", type=animation_path, default=Path("cellular_ants_demo.gif"), help="animation path (.gif or .mp4)"
    )
    demo.add_argument("--fps", type=positive_int, default=5, help="frames per second (default 5)")
    demo.add_argument("--no-gif", action="store_true", help="do not write the animation")
    demo.set_defaults(func=cmd_demo)


def _add_evaluate(sub: Any, policies: str) -> None:
    ev = sub.add_parser("evaluate", help="evaluate a policy on a protocol suite or a scenario")
    ev.add_argument("--policy", default="ca_rules", help=f"policy: {policies} (default ca_rules)")
    ev.add_argument(
        "--checkpoint",
        default=None,
        help="an SB3 PPO checkpoint (.zip) or an RLlib checkpoint directory (baselines/train_rllib.py) "
        "to evaluate instead of --policy",
    )
    target = ev.add_mutually_exclusive_group()
    target.add_argument("--suite", default="paper", help=f"protocol suite: {', '.join(suite_names())} (default paper)")
    target.add_argument("--scenario", help="a scenario instead of a suite")
    ev.add_argument("--seed", type=int, help="first seed with --scenario (default 0)")
    ev.add_argument("--backend", choices=BACKEND_NAMES, help="backend with --scenario (default grid)")
    ev.add_argument("--episodes", type=positive_int, help="episodes with --scenario (default 10)")
    ev.add_argument("--quick", action="store_true", help="the quick version of the suite")
    ev.add_argument("--workers", type=positive_int, default=1, help="worker processes (default 1)")
    add_ray_option(ev)
    ev.add_argument("--out", type=Path, help="append the records to this JSON-lines file")
    ev.add_argument("--no-progress", action="store_true", help="no progress bar")
    ev.set_defaults(func=cmd_evaluate)


def _add_leaderboard(sub: Any, policies: str) -> None:
    lb = sub.add_parser("leaderboard", help="evaluate policies on the protocol and write the leaderboard")
    lb.add_argument(
        "--policies",
        nargs="+",
        default=list(DEFAULT_POLICIES),
        help=f"policies: {policies} (default: {' '.join(DEFAULT_POLICIES)})",
    )
    lb.add_argument(
        "--checkpoint",
        nargs="*",
        default=[],
        help="checkpoints to rank as well (SB3 or recurrent actors' .zip files, or RLlib checkpoint directories)",
    )
    lb.add_argument("--quick", action="store_true", help="quick protocol (under two minutes)")
    lb.add_argument("--workers", type=positive_int, default=2, help="worker processes (default 2)")
    add_ray_option(lb)
    lb.add_argument(
        "--out",
        type=Path,
        default=Path("leaderboard"),
        help="output folder (default: ./leaderboard; the committed results: --out benchmarks/results, or "
        "python benchmarks/leaderboard.py); a quick run writes LEADERBOARD_quick.md/.csv",
    )
    lb.add_argument("--no-progress", action="store_true", help="no progress bar")
    lb.add_argument("--no-plots", action="store_true", help="skip the PNG plots")
    lb.add_argument(
        "--export",
        nargs=2,
        metavar=("FORMAT", "FILE"),
        help="also write the table's episodes to FILE; FORMAT: marl-eval (raw-data JSON for marl-eval, rliable)",
    )
    lb.add_argument(
        "--improvement",
        action="store_true",
        help="also write LEADERBOARD_improvement.md: each policy's probability of improvement over the CA rules "
        "per suite (rliable; about a second per policy and suite)",
    )
    lb.add_argument(
        "--protocol",
        choices=PROTOCOL_VERSIONS,
        default=PROTOCOL_VERSION,
        help=f"protocol version (default {PROTOCOL_VERSION}; earlier ones stay reproducible)",
    )
    lb.set_defaults(func=cmd_leaderboard)


def _add_bench(sub: Any) -> None:
    bench = sub.add_parser("bench", help="throughput of the ParallelEnv API with random actions")
    bench.add_argument("--scenario", default="paper_rect", help="scenario (default paper_rect)")
    bench.add_argument("--steps", type=positive_int, default=20_000, help="env steps (default 20000)")
    bench.add_argument("--seed", type=int, default=0, help="seed (default 0)")
    bench.add_argument(
        "--infos",
        choices=INFO_MODES,
        default="fresh",
        help="EnvConfig.infos: new info dicts every step (default fresh) or updated in place",
    )
    bench.set_defaults(func=cmd_bench)


def _add_render(sub: Any, policies: str) -> None:
    render = sub.add_parser("render", help="render a scenario's episode (or a logged one) to GIF or MP4")
    render.add_argument("--scenario", default="paper_rect", help="scenario (default paper_rect)")
    render.add_argument(
        "--policy", default=None, help=f"policy: {policies} (default ca_rules, or the logged one with --episode)"
    )
    render.add_argument("--seed", type=int, default=0, help="seed (default 0)")
    render.add_argument("--backend", choices=BACKEND_NAMES, default="grid", help="backend (default grid)")
    render.add_argument("--episode", type=Path, help="a JSON-lines log: render its record number --index")
    render.add_argument("--index", type=int, default=0, help="record number in --episode (default 0)")
    render.add_argument("--out", type=animation_path, default=Path("episode.gif"), help="output (.gif or .mp4)")
    render.add_argument("--fps", type=positive_int, default=5, help="frames per second (default 5)")
    render.set_defaults(func=cmd_render)


def _add_replay(sub: Any, policies: str) -> None:
    replay = sub.add_parser(
        "replay", help="play an episode (or a logged one) into one self-contained HTML page: play, pause, scrub"
    )
    replay.add_argument(
        "log", nargs="?", type=Path, help="a JSON-lines episode log (or its .xz): replay record --index"
    )
    replay.add_argument("--index", type=int, default=0, help="record number in LOG (default 0)")
    replay.add_argument("--scenario", default="paper_rect", help="scenario without LOG (default paper_rect)")
    replay.add_argument(
        "--policy", default=None, help=f"policy: {policies} (default ca_rules, or the logged one with LOG)"
    )
    replay.add_argument("--seed", type=int, default=0, help="seed without LOG (default 0)")
    replay.add_argument("--backend", choices=BACKEND_NAMES, default="grid", help="backend without LOG (default grid)")
    replay.add_argument("--out", type=Path, default=Path("replay.html"), help="output .html (default replay.html)")
    replay.set_defaults(func=cmd_replay)


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    for name in ("steps", "fps", "episodes", "workers"):  # argparse hands '--opt=--' over as a list, untyped
        value = getattr(args, name, None)
        if value is not None and (isinstance(value, bool) or not isinstance(value, int)):
            parser.error(f"argument --{name}: must be an integer >= 1, got {value!r}")
    try:
        result: int = args.func(args)
    except (ValueError, ImportError, OSError) as err:
        parser.error(f"{args.command}: {err}")
    return result


if __name__ == "__main__":
    sys.exit(main())
