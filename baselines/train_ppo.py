"""Train PPO with one policy shared by every robot on the batched vector env.

    python baselines/train_ppo.py --config baselines/ppo_config.json --seed 0 \\
        --total-steps 5000000 --out baselines/runs/ppo_seed0 [--resume]

Trains on the training seeds of procedural families (a new map per environment and episode):
``"scenario"`` names one family (or a list of families and presets of one size), or ``"parts"``
lists several such mixtures of different sizes, ``{"scenario": ..., "n_envs": ...}`` each, whose
slots one policy learns on together (``training/mixture.py``). ``"fields"`` names the
observation fields the policy reads (default: all; e.g. the size-free ones without the raw
offsets), recorded beside the checkpoint so that evaluation reads the same; ``"rewards"`` sets
the reward weights (``RewardWeights``).
Every ``checkpoint_every_steps`` it writes ``checkpoint.zip`` (atomically, with ``checkpoint.json``
beside it: the config, seed, steps, package and library versions); every ``eval.every_steps``
it evaluates the deterministic policy on validation maps (``eval.families``: each family's
seeds 2,000,000 and up, which no evaluation suite contains), appends the result to ``curve.jsonl`` and keeps the best as
``best.zip`` (chosen on validation maps; the leaderboard ranks the final checkpoint on held-out
maps); ``--eval-every`` sets that period (default: the config's, at most 1M steps). SB3's
logger writes the training statistics (episode reward and length, losses, entropy, steps/s)
to stdout (``--quiet``: not), ``OUT/logs/progress.csv`` and, when ``tensorboard`` is installed
(the ``[train]`` extra), TensorBoard event files in ``OUT/logs``; a tqdm bar on stderr shows the
steps, steps/s and the mean episode reward; at the end ``curve.png`` plots the validation curve
(with matplotlib, the ``[bench]`` extra). ``--resume`` continues from ``checkpoint.zip`` without
losing it: it loads the checkpoint with SB3's own loader, which unpickles and so executes code
from the file; resume only your own runs (evaluation never does this: see
``cellular_ants_env/training/checkpoint.py``). Needs the ``[train]`` extra.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import torch
from stable_baselines3 import PPO
from stable_baselines3.common.callbacks import BaseCallback
from stable_baselines3.common.logger import configure
from stable_baselines3.common.vec_env import VecMonitor
from tqdm import tqdm

from cellular_ants_env.evaluation.episode import provenance
from cellular_ants_env.files import atomic_path, write_text
from cellular_ants_env.layout import FIELD_SIZES
from cellular_ants_env.training.checkpoint import ALGORITHMS
from cellular_ants_env.training.mixture import MixtureVecEnv
from cellular_ants_env.training.vec_env import CellularAntsVecEnv


def save_model(model: Any, path: Path, meta: dict[str, Any]) -> None:
    """The model and its ``.json`` metadata, each replaced atomically."""
    with atomic_path(path) as tmp:  # ends in .zip, so SB3 saves to it as it is
        model.save(tmp)
    write_text(path.with_suffix(".json"), json.dumps(meta, indent=2, sort_keys=True))


def eval_families(config: dict[str, Any]) -> list[str]:
    """The validation families of ``config["eval"]``: ``"families"`` (a list) or one ``"family"``,
    checked against the procedural families."""
    from cellular_ants_env.scenarios import FAMILIES

    spec = config["eval"]
    names = spec.get("families", [spec["family"]] if "family" in spec else None)
    if not isinstance(names, list) or not names:
        raise ValueError('eval: give "families" (a list of family names) or "family"')
    unknown = [n for n in names if n not in FAMILIES]
    if unknown:
        raise ValueError(f"eval.families: unknown family {unknown}; allowed: {', '.join(sorted(FAMILIES))}")
    return names


def evaluate_maps(
    model: Any,
    families: list[str],
    maps: int,
    fields: list[tuple[str, int]],
    make_policy: Callable[[Any], Any] | None = None,
) -> dict[str, Any]:
    """Deterministic policy on each family's first ``maps`` validation maps (seeds 2,000,000 and
    up, in no evaluation suite): success, robots home and collisions, per family and their mean.
    The policy is ``model`` reading ``fields``, or ``make_policy(env)`` when given."""
    from cellular_ants_env.training.policy import PPOPolicy
    from cellular_ants_env.training.validation import validation_scores

    def make(env: Any) -> Any:
        return make_policy(env) if make_policy is not None else PPOPolicy(env, model=model, fields=fields)

    per = {family: validation_scores(family, maps, make) for family in families}
    mean = {m: sum(r[m] for r in per.values()) / len(per) for m in ("success", "robots_home", "collisions")}
    return {**mean, "families": per}


def training_env(config: dict[str, Any], seed: int) -> tuple[MixtureVecEnv, list[list[Any]]]:
    """The vector env of ``config`` (its ``parts``, or its one ``scenario``) and the fields it shows."""
    parts = config.get("parts") or [{"scenario": config["scenario"], "n_envs": config["n_envs"]}]
    options = {"slot_swaps": config["slot_swaps"]}
    if "rewards" in config:
        options["rewards"] = config["rewards"]
    vecs = [
        CellularAntsVecEnv(
            part["scenario"], n_envs=part["n_envs"], max_cycles=config.get("max_cycles"), seed=seed + k, **options
        )
        for k, part in enumerate(parts)
    ]
    fields = observation_fields(config)
    return MixtureVecEnv(vecs, [(n, k) for n, k in fields]), fields


def observation_fields(config: dict[str, Any]) -> list[list[Any]]:
    """The ``[name, size]`` fields of ``config["fields"]`` (default: all), checked by name."""
    sizes = dict(FIELD_SIZES)
    names = config.get("fields") or [name for name, _ in FIELD_SIZES]
    unknown = [n for n in names if n not in sizes]
    if unknown:
        raise ValueError(f"fields: unknown observation field(s) {unknown}; allowed: {', '.join(sizes)}")
    return [[name, sizes[name]] for name in names]


#: The longest validation period by default (agent-steps).
EVAL_EVERY_MAX = 1_000_000


def logger_formats(quiet: bool) -> list[str]:
    """SB3 logger outputs: stdout (unless ``quiet``), CSV, and TensorBoard when it is installed."""
    import importlib.util

    formats = [] if quiet else ["stdout"]
    formats.append("csv")
    if importlib.util.find_spec("tensorboard") is not None:
        formats.append("tensorboard")
    return formats


class Progress(BaseCallback):  # type: ignore[misc]
    """A tqdm bar (steps, steps/s, mean episode reward), periodic validation and checkpoints."""

    def __init__(
        self,
        out: Path,
        config: dict[str, Any],
        seed: int,
        total: int,
        fields: list[list[Any]],
        algo: str = "ppo",
        eval_every: int | None = None,
    ) -> None:
        super().__init__()
        self.out, self.config, self.seed, self.total, self.fields = out, config, seed, total, fields
        self.algo = algo
        self.families = eval_families(config)
        self.eval_every = eval_every or min(int(config["eval"]["every_steps"]), EVAL_EVERY_MAX)
        self.next_eval = self.next_ckpt = 0
        self.best: tuple[float, float, float] = (-1.0, -1.0, float("-inf"))
        self.started = time.time()
        self.deadline: float | None = None
        self.bar: Any = None
        self.wrote_best = False

    def meta(self) -> dict[str, Any]:
        return {
            "config": self.config,
            "seed": self.seed,
            "steps": int(self.num_timesteps),
            "observation_layout": self.fields,  # read by the safe loader (training/checkpoint.py)
            "algorithm": self.algo,  # maskable_ppo: evaluation chooses among the allowed moves
            **provenance(),
        }

    def _on_training_start(self) -> None:
        self.first_step = self.num_timesteps
        self.next_eval = (self.num_timesteps // self.eval_every + 1) * self.eval_every
        self.bar = tqdm(total=self.total, unit="step", unit_scale=True, file=sys.stderr, desc="training")
        self.next_ckpt = (self.num_timesteps // self.config["checkpoint_every_steps"] + 1) * self.config[
            "checkpoint_every_steps"
        ]
        best_meta = self.out / "best.json"
        if best_meta.exists():
            found = json.loads(best_meta.read_text()).get("eval", {})
            self.best = (found.get("robots_home", -1.0), found.get("success", -1.0), -found.get("collisions", 0.0))

    def _on_step(self) -> bool:
        done = self.num_timesteps
        # this run's share: with --resume, SB3 adds --total-steps to the checkpoint's steps
        ran = max(0, min(self.total, done - self.first_step))
        if ran > self.bar.n:
            self.bar.update(ran - self.bar.n)
            rewards = [info["r"] for info in self.model.ep_info_buffer or ()]
            if rewards:
                self.bar.set_postfix(reward=f"{sum(rewards) / len(rewards):.2f}", refresh=False)
        if self.deadline is not None and time.time() > self.deadline:
            self.bar.write("  time budget reached")
            return False
        if done >= self.next_ckpt:
            save_model(self.model, self.out / "checkpoint.zip", self.meta())
            self.next_ckpt += self.config["checkpoint_every_steps"]
        if done >= self.next_eval:
            fields = [(name, size) for name, size in self.fields]
            result = evaluate_maps(self.model, self.families, self.config["eval"]["maps"], fields)
            entry = {"steps": done, "seconds": time.time() - self.started, **result}
            with open(self.out / "curve.jsonl", "a") as handle:
                handle.write(json.dumps(entry) + "\n")
            self.bar.write(f"  validation at {done:,} steps: {result}")
            for key, value in result.items():
                if isinstance(value, (int, float)):
                    self.logger.record(f"validation/{key}", value)
            score = (result["robots_home"], result["success"], -result["collisions"])
            if score > self.best:
                self.best = score
                save_model(self.model, self.out / "best.zip", {**self.meta(), "eval": result})
                self.wrote_best = True
            self.next_eval += self.eval_every
        return True

    def _on_training_end(self) -> None:
        if self.bar is not None:
            self.bar.close()


def plot_curve(out: Path) -> Path | None:
    """``OUT/curve.png`` from ``OUT/curve.jsonl`` (None without evaluations or matplotlib)."""
    import importlib.util

    curve = out / "curve.jsonl"
    if not curve.is_file() or not curve.read_text().strip() or importlib.util.find_spec("matplotlib") is None:
        return None
    sys.path.insert(0, str(Path(__file__).parent))
    import plot_curve as plotter

    plotter.main([str(curve), str(out / "curve.png")])
    return out / "curve.png"


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--config", type=Path, default=Path(__file__).with_name("ppo_config.json"))
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument(
        "--total-steps", type=int, default=5_000_000, help="agent-steps of this run (default 5M; with --resume, more)"
    )
    parser.add_argument("--out", type=Path, default=Path("baselines/runs/ppo"))
    parser.add_argument("--resume", action="store_true", help="continue from OUT/checkpoint.zip")
    parser.add_argument("--threads", type=int, default=1, help="torch threads (default 1)")
    parser.add_argument("--max-minutes", type=float, default=None, help="stop (and save) after this wall time")
    parser.add_argument(
        "--eval-every",
        type=int,
        default=None,
        help=f"agent-steps between validations (default: the config's eval.every_steps, at most {EVAL_EVERY_MAX:,})",
    )
    parser.add_argument(
        "--quiet", action="store_true", help="no SB3 statistics table on stdout (CSV/TensorBoard still)"
    )
    parser.add_argument(
        "--algo",
        choices=ALGORITHMS,
        default="ppo",
        help="ppo (stable-baselines3) or maskable_ppo (sb3-contrib: PPO over the env's action masks)",
    )
    args = parser.parse_args(argv)
    if args.eval_every is not None and args.eval_every < 1:
        parser.error(f"--eval-every must be >= 1, got {args.eval_every}")
    config = json.loads(args.config.read_text())
    torch.set_num_threads(args.threads)
    args.out.mkdir(parents=True, exist_ok=True)
    try:
        eval_families(config)
        mixture, fields = training_env(config, args.seed)
    except ValueError as err:
        parser.error(f"{args.config}: {err}")
    env = VecMonitor(mixture)
    ppo = dict(config["ppo"])
    net_arch = ppo.pop("net_arch")
    checkpoint = args.out / "checkpoint.zip"
    algorithm: Any = PPO
    if args.algo == "maskable_ppo":
        from sb3_contrib import MaskablePPO

        algorithm = MaskablePPO
    if args.resume:
        if not checkpoint.exists():
            parser.error(f"--resume: no checkpoint at {checkpoint}")
        model = algorithm.load(checkpoint, env=env, device="cpu")
    else:
        model = algorithm("MlpPolicy", env, seed=args.seed, device="cpu", policy_kwargs={"net_arch": net_arch}, **ppo)
    model.set_logger(configure(str(args.out / "logs"), logger_formats(args.quiet)))
    callback = Progress(args.out, config, args.seed, args.total_steps, fields, args.algo, args.eval_every)
    if args.max_minutes is not None:
        callback.deadline = time.time() + 60 * args.max_minutes
    model.learn(total_timesteps=args.total_steps, callback=callback, reset_num_timesteps=not args.resume)
    save_model(model, checkpoint, callback.meta())
    written = [checkpoint, args.out / "logs" / "progress.csv", args.out / "curve.jsonl", plot_curve(args.out)]
    written.append(args.out / "best.zip")  # this run's or an earlier one's (with --resume)
    shown = ", ".join(str(p) for p in written if p is not None and p.exists())
    print(f"done: {model.num_timesteps:,} steps; wrote {shown}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
