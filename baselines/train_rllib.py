"""Train PPO with RLlib (new API stack) over the ParallelEnv, one policy shared by every robot.

    python baselines/train_rllib.py --iterations 20 --num-env-runners 2 --out baselines/runs/rllib
    python baselines/train_rllib.py --address auto --num-env-runners 32 ...   # on a Ray cluster

The env is ``ParallelPettingZooEnv(parallel_env(family))``: a new training map of the family at
every reset (default ``mixed``; a family of one size). Every robot maps to the policy ``shared``.
After every iteration it prints one line (agent-steps, mean episode return), evaluates the
deterministic policy on ``--val-maps`` validation maps (the family's seeds 2,000,000 and up,
which no evaluation suite holds) every ``--val-every`` iterations, and saves the algorithm to
``--out`` with ``save_to_path(..., use_msgpack=True)`` plus ``cellular_ants.json`` (the policy id,
activation and observation layout): ``cellular-ants evaluate --checkpoint OUT`` and ``leaderboard
--checkpoint OUT`` read the weights from it without unpickling anything. Each iteration's
statistics (agent-steps, mean return, seconds, validation scores when run) go to
``OUT_logs/progress.csv`` and, when ``tensorboard`` is installed (the ``[train]`` extra), to
TensorBoard event files in ``OUT_logs``; the validations to ``OUT_curve.jsonl``, plotted at the
end as ``OUT_curve.png`` (with matplotlib, the ``[bench]`` extra). ``--resume`` continues
from ``--out`` with RLlib's own loader, which unpickles the checkpoint's classes: resume only
your own runs. Needs the ``[ray]`` and ``[train]`` extras; torch uses one thread per process.
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import sys
import time
from pathlib import Path
from typing import Any

os.environ.setdefault("OMP_NUM_THREADS", "1")

POLICY_ID = "shared"
HIDDEN = (128, 128)


def build(args: argparse.Namespace) -> Any:
    from ray.rllib.algorithms.ppo import PPOConfig
    from ray.rllib.core.rl_module.default_model_config import DefaultModelConfig
    from ray.tune.registry import register_env

    from cellular_ants_env.training.rllib_env import make_env

    register_env("cellular_ants", make_env)
    config = (
        PPOConfig()
        .environment("cellular_ants", env_config={"scenario": args.scenario})
        .env_runners(num_env_runners=args.num_env_runners)
        .multi_agent(policies={POLICY_ID}, policy_mapping_fn=lambda agent_id, *a, **k: POLICY_ID)
        .rl_module(model_config=DefaultModelConfig(fcnet_hiddens=list(HIDDEN), fcnet_activation="tanh"))
        .training(
            train_batch_size_per_learner=args.batch,
            minibatch_size=min(args.batch, 1000),
            num_epochs=args.epochs,
            lr=3e-4,
            gamma=0.97,
        )
        .debugging(seed=args.seed)
    )
    return config.build_algo()


def validate(out: Path, scenario: str, maps: int) -> dict[str, float]:
    """The saved checkpoint's deterministic policy on the first validation maps (our safe loader)."""
    from cellular_ants_env.training.policy import PPOPolicy
    from cellular_ants_env.training.validation import validation_scores

    return validation_scores(scenario, maps, lambda env: PPOPolicy(env, path=out))


def save(algo: Any, out: Path) -> None:
    """Save to a temporary folder beside ``out``, then swap it in: ``out`` is never half-written."""
    from cellular_ants_env.layout import FIELD_SIZES
    from cellular_ants_env.training.rllib_checkpoint import SIDECAR

    tmp = out.with_name(out.name + ".saving")
    shutil.rmtree(tmp, ignore_errors=True)
    algo.save_to_path(str(tmp.resolve()), use_msgpack=True)
    meta = {"policy_id": POLICY_ID, "activation": "tanh", "hidden": list(HIDDEN), "observation_layout": FIELD_SIZES}
    (tmp / SIDECAR).write_text(json.dumps(meta, indent=1))
    old = out.with_name(out.name + ".old")
    shutil.rmtree(old, ignore_errors=True)
    if out.exists():
        out.rename(old)
    tmp.rename(out)
    shutil.rmtree(old, ignore_errors=True)


class TrainingLog:
    """One row per iteration to ``progress.csv`` (a header when the file is new; appended and
    flushed row by row, so a killed run keeps every finished iteration) and to TensorBoard."""

    FIELDS = ("iteration", "agent_steps", "mean_return", "seconds", "success", "robots_home", "collisions")

    def __init__(self, folder: Path) -> None:
        import csv
        import importlib.util

        folder.mkdir(parents=True, exist_ok=True)
        self.path = folder / "progress.csv"
        new = not self.path.exists()
        self._file = self.path.open("a", newline="")
        self._csv = csv.DictWriter(self._file, fieldnames=self.FIELDS)
        if new:
            self._csv.writeheader()
        self._board: Any = None
        if importlib.util.find_spec("tensorboard") is not None:
            from torch.utils.tensorboard import SummaryWriter

            self._board = SummaryWriter(str(folder))

    def write(self, row: dict[str, Any]) -> None:
        self._csv.writerow({k: row.get(k, "") for k in self.FIELDS})
        self._file.flush()
        if self._board is not None:
            for key, value in row.items():
                if key not in ("iteration", "agent_steps") and isinstance(value, (int, float)):
                    self._board.add_scalar(f"train/{key}", value, global_step=int(row["agent_steps"]))

    def close(self) -> None:
        self._file.close()
        if self._board is not None:
            self._board.close()


def plot(curve: Path) -> Path | None:
    """``curve``'s validation points as a PNG beside it (None without points or matplotlib)."""
    import importlib.util

    if not curve.is_file() or not curve.read_text().strip() or importlib.util.find_spec("matplotlib") is None:
        return None
    sys.path.insert(0, str(Path(__file__).parent))
    import plot_curve

    png = curve.with_suffix(".png")
    plot_curve.main([str(curve), str(png)])
    return png


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--scenario", default="mixed", help="a family of one size to train on (default mixed)")
    parser.add_argument("--iterations", type=int, default=20, help="training iterations (default 20)")
    parser.add_argument("--num-env-runners", type=int, default=0, help="RLlib env runners (default 0: the driver)")
    parser.add_argument("--address", default=None, help="a Ray cluster to join ('auto'; default: start Ray here)")
    parser.add_argument("--batch", type=int, default=4000, help="agent-steps per iteration (default 4000)")
    parser.add_argument("--epochs", type=int, default=4, help="epochs per iteration (default 4)")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--val-every", type=int, default=5, help="iterations between validations (default 5)")
    parser.add_argument("--val-maps", type=int, default=10, help="validation maps (default 10)")
    parser.add_argument("--out", type=Path, required=True, help="checkpoint folder (written after each iteration)")
    parser.add_argument("--resume", action="store_true", help="continue from --out (RLlib's loader: own runs only)")
    args = parser.parse_args(argv)
    for name in ("iterations", "batch", "epochs", "val_every"):
        if getattr(args, name) < 1:
            parser.error(f"--{name.replace('_', '-')} must be at least 1, got {getattr(args, name)}")
    if args.num_env_runners < 0 or args.val_maps < 0:
        parser.error("--num-env-runners and --val-maps must be at least 0")
    from cellular_ants_env.scenarios import FAMILIES

    if args.scenario not in FAMILIES or not FAMILIES[args.scenario].fixed_shape:
        fixed = ", ".join(n for n, f in FAMILIES.items() if f.fixed_shape)
        parser.error(f"--scenario must be a family of one size ({fixed}), got {args.scenario!r}")
    if args.resume and not (args.out / "rllib_checkpoint.json").is_file():
        parser.error(f"--resume: {args.out} holds no RLlib checkpoint")

    import ray
    import torch

    torch.set_num_threads(1)
    ray.init(address=args.address, include_dashboard=False, log_to_driver=False, configure_logging=False)
    try:
        algo = build(args)
        if args.resume:
            algo.restore_from_path(str(args.out.resolve()))
        curve = args.out.with_name(args.out.name + "_curve.jsonl")
        training_log = TrainingLog(args.out.with_name(args.out.name + "_logs"))
        for i in range(1, args.iterations + 1):
            start = time.perf_counter()
            result = algo.train()
            runners = result.get("env_runners", {})
            lifetime = runners.get("num_agent_steps_sampled_lifetime", 0) or 0
            steps = int(sum(lifetime.values()) if isinstance(lifetime, dict) else lifetime)  # per agent, summed
            ret = runners.get("agent_episode_returns_mean", {}) or {}
            mean_return = float(sum(ret.values()) / len(ret)) if ret else float("nan")
            save(algo, args.out)
            seconds = time.perf_counter() - start
            line = f"iteration {i}/{args.iterations}: {steps:,} agent-steps, mean return {mean_return:.2f}, "
            line += f"{seconds:.1f} s"
            row: dict[str, Any] = {"iteration": i, "agent_steps": steps, "mean_return": mean_return, "seconds": seconds}
            if args.val_maps and (i % args.val_every == 0 or i == args.iterations):
                found = validate(args.out, args.scenario, args.val_maps)
                line += f", validation {found}"
                row.update(found)
                with curve.open("a") as log:  # "steps" as in train_ppo.py's curves (plot_curve.py reads it)
                    log.write(json.dumps({"iteration": i, "agent_steps": steps, "steps": steps, **found}) + "\n")
            training_log.write(row)
            print(line, flush=True)
        training_log.close()
        algo.stop()
    finally:
        ray.shutdown()
    written = [args.out, training_log.path, curve, plot(curve)]
    print("wrote " + ", ".join(str(p) for p in written if p is not None and p.exists()))
    return 0


if __name__ == "__main__":
    sys.exit(main())
