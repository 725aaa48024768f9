"""Train MAPPO: one actor shared by every robot, reading its own observation, and a centralised
critic reading the env's global state, with TorchRL's PPO on the batched TorchRL env.

    python baselines/train_mappo.py --config baselines/mappo_config.json --seed 0 \\
        --max-minutes 24 --out baselines/runs/mappo_seed0

The env is :class:`~cellular_ants_env.integrations.torchrl_env.CellularAntsTorchEnv` over the
config's ``"scenario"`` (families of one size: the critic's input is that size's state), a new
training map per environment and episode. The actor is MaskablePPO's MLP actor (the same
network as ``train_ppo.py --algo maskable_ppo``), over the observation fields of ``"fields"``,
choosing among the moves the robot's mask allows; it is saved as an SB3 checkpoint
(``"algorithm": "mappo"`` beside it) that evaluation reads with the safe loader, on any map
size. The critic (training only) embeds the global state once per environment and gives each
robot a value from that embedding and the robot's own observation (the agent-specific global
state of MAPPO). Every ``eval.every_steps`` agent-steps it evaluates the deterministic actor on
validation maps (seeds 2,000,000 and up, in no evaluation suite), appends to ``curve.jsonl``,
logs to ``logs/progress.csv`` and keeps the best as ``best.zip``; at the end it writes
``checkpoint.zip``. Needs the ``integrations`` and ``train`` extras (torchrl, sb3-contrib).
"""

from __future__ import annotations

import argparse
import csv
import json
import sys
import time
from pathlib import Path
from typing import Any

import torch
from tensordict.nn import TensorDictModule
from torch import nn
from torchrl.collectors import Collector
from torchrl.data import LazyTensorStorage, ReplayBuffer
from torchrl.data.replay_buffers.samplers import SamplerWithoutReplacement
from torchrl.modules import MaskedCategorical, ProbabilisticActor
from torchrl.objectives import ClipPPOLoss, ValueEstimators

sys.path.insert(0, str(Path(__file__).parent))
from train_ppo import eval_families, evaluate_maps, observation_fields, save_model

from cellular_ants_env.evaluation.episode import provenance
from cellular_ants_env.files import write_text
from cellular_ants_env.integrations.torchrl_env import CellularAntsTorchEnv


class Actor(nn.Module):
    """Logits of the moves from the fields ``columns`` of each observation (SB3's actor layers)."""

    def __init__(self, policy_net: nn.Module, action_net: nn.Module, columns: torch.Tensor) -> None:
        super().__init__()
        self.policy_net, self.action_net = policy_net, action_net
        self.register_buffer("columns", columns)

    def forward(self, observation: torch.Tensor) -> torch.Tensor:
        return self.action_net(self.policy_net(observation[..., self.columns]))


class Critic(nn.Module):
    """Each robot's value from an embedding of its environment's global state and its own fields."""

    def __init__(self, state_size: int, fields: int, columns: torch.Tensor, width: int, arch: list[int]) -> None:
        super().__init__()
        self.register_buffer("columns", columns)
        self.embed = nn.Sequential(nn.Linear(state_size, width), nn.Tanh())
        layers: list[nn.Module] = []
        inputs = width + fields
        for size in arch:
            layers += [nn.Linear(inputs, size), nn.Tanh()]
            inputs = size
        layers.append(nn.Linear(inputs, 1))
        self.head = nn.Sequential(*layers)

    def forward(self, state: torch.Tensor, observation: torch.Tensor) -> torch.Tensor:
        shared = self.embed(state).unsqueeze(-2).expand(*observation.shape[:-1], -1)
        return self.head(torch.cat([shared, observation[..., self.columns]], dim=-1))


def sb3_model(config: dict[str, Any], fields: list[list[Any]], seed: int) -> Any:
    """A MaskablePPO model with the actor's architecture over ``fields`` (its actor is trained
    here; the model is what is saved): the imitation script's MLP learner."""
    from train_imitation import MLPLearner

    spec = {"fields": [n for n, _ in fields], "net_arch": config["mappo"]["net_arch"]}
    return MLPLearner([(n, k) for n, k in fields], spec, seed).model


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--config", type=Path, default=Path(__file__).with_name("mappo_config.json"))
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--total-steps", type=int, default=400_000_000, help="agent-steps (default 400M)")
    parser.add_argument("--max-minutes", type=float, default=None, help="stop (and save) after this wall time")
    parser.add_argument("--out", type=Path, default=Path("baselines/runs/mappo"))
    parser.add_argument("--threads", type=int, default=1, help="torch threads (default 1)")
    args = parser.parse_args(argv)
    config = json.loads(args.config.read_text())
    try:
        families = eval_families(config)
        fields = observation_fields(config)
    except ValueError as err:
        parser.error(f"{args.config}: {err}")
    if (args.out / "checkpoint.zip").exists():
        parser.error(f"--out: {args.out} already holds a run (checkpoint.zip); choose another folder")
    torch.set_num_threads(args.threads)
    torch.manual_seed(args.seed)
    args.out.mkdir(parents=True, exist_ok=True)
    hp = config["mappo"]
    options: dict[str, Any] = {"slot_swaps": config["slot_swaps"]}
    if "rewards" in config:
        options["rewards"] = config["rewards"]
    env = CellularAntsTorchEnv(config["scenario"], n_envs=config["n_envs"], seed=args.seed, **options)
    robots = env.n_robots
    columns = torch.as_tensor(env.layout.columns([(n, k) for n, k in fields]))

    model = sb3_model(config, fields, args.seed)
    actor = Actor(model.policy.mlp_extractor.policy_net, model.policy.action_net, columns)
    policy = ProbabilisticActor(
        TensorDictModule(actor, in_keys=[("robot", "observation")], out_keys=[("robot", "logits")]),
        in_keys={"logits": ("robot", "logits"), "mask": ("robot", "action_mask")},
        out_keys=[("robot", "action")],
        distribution_class=MaskedCategorical,
        return_log_prob=True,
        log_prob_key=("robot", "sample_log_prob"),
    )
    critic_net = Critic(env.state_layout.size, len(columns), columns, hp["critic_state_width"], hp["critic_arch"])
    critic = TensorDictModule(
        critic_net, in_keys=["state", ("robot", "observation")], out_keys=[("robot", "state_value")]
    )
    loss = ClipPPOLoss(
        actor_network=policy,
        critic_network=critic,
        clip_epsilon=hp["clip_range"],
        entropy_coeff=hp["ent_coef"],
        critic_coeff=0.5,
        normalize_advantage=True,
    )
    loss.set_keys(
        reward=("robot", "reward"),
        action=("robot", "action"),
        sample_log_prob=("robot", "sample_log_prob"),
        value=("robot", "state_value"),
        done=("robot", "done"),
        terminated=("robot", "terminated"),
    )
    loss.make_value_estimator(ValueEstimators.GAE, gamma=hp["gamma"], lmbda=hp["gae_lambda"])
    optimiser = torch.optim.Adam(loss.parameters(), lr=hp["learning_rate"])

    frames = config["n_envs"] * hp["steps_per_batch"]
    collector = Collector(
        env, policy, frames_per_batch=frames, total_frames=-1, device="cpu", auto_register_policy_transforms=False
    )
    buffer = ReplayBuffer(storage=LazyTensorStorage(frames), sampler=SamplerWithoutReplacement(), batch_size=1)
    minibatch = max(1, hp["minibatch_rows"] // robots)  # environment-steps, each of N robots
    eval_every, maps = int(config["eval"]["every_steps"]), int(config["eval"]["maps"])
    started = time.time()
    deadline = None if args.max_minutes is None else started + 60 * args.max_minutes
    steps, next_eval, best = 0, eval_every, (-1.0, -1.0, float("-inf"))
    log_path = args.out / "logs" / "progress.csv"
    log_path.parent.mkdir(exist_ok=True)
    fieldnames = ["steps", "seconds", "reward", "loss_objective", "loss_critic", "loss_entropy", "entropy"]

    def meta(extra: dict[str, Any] | None = None) -> dict[str, Any]:
        return {
            "config": config,
            "seed": args.seed,
            "steps": steps,
            "observation_layout": fields,
            "algorithm": "mappo",
            **provenance(),
            **(extra or {}),
        }

    with open(log_path, "w", newline="") as handle:
        writer = csv.DictWriter(handle, fieldnames=fieldnames)
        writer.writeheader()
        for data in collector:
            shape = data.get(("next", "robot", "reward")).shape
            for key in ("done", "terminated"):
                data.set(("next", "robot", key), data.get(("next", key)).unsqueeze(-1).expand(shape))
            with torch.no_grad():
                loss.value_estimator(
                    data, params=loss.critic_network_params, target_params=loss.target_critic_network_params
                )
            buffer.extend(data.reshape(-1))
            sums: dict[str, float] = {}
            for _ in range(hp["epochs"]):
                for _ in range(max(1, frames // minibatch)):
                    batch = buffer.sample(minibatch)
                    parts = loss(batch)
                    total = parts["loss_objective"] + parts["loss_critic"] + parts["loss_entropy"]
                    optimiser.zero_grad()
                    total.backward()
                    nn.utils.clip_grad_norm_(loss.parameters(), hp["max_grad_norm"])
                    optimiser.step()
                    for name in ("loss_objective", "loss_critic", "loss_entropy", "entropy"):
                        sums[name] = float(parts[name].detach())
            collector.update_policy_weights_()
            steps += frames * robots
            reward = float(data.get(("next", "robot", "reward")).mean())
            writer.writerow({"steps": steps, "seconds": round(time.time() - started, 1), "reward": reward, **sums})
            handle.flush()
            if steps >= next_eval:
                result = evaluate_maps(model, families, maps, [(n, k) for n, k in fields], None)
                entry = {"steps": steps, "seconds": time.time() - started, **result}
                with open(args.out / "curve.jsonl", "a") as curve:
                    curve.write(json.dumps(entry) + "\n")
                print(f"validation at {steps:,} agent-steps ({entry['seconds']:.0f} s): {result}", flush=True)
                score = (result["robots_home"], result["success"], -result["collisions"])
                if score > best:
                    best = score
                    save_model(model, args.out / "best.zip", meta({"eval": result}))
                next_eval += eval_every
            if steps >= args.total_steps or (deadline is not None and time.time() > deadline):
                break
    collector.shutdown()
    save_model(model, args.out / "checkpoint.zip", meta())
    write_text(args.out / "run.json", json.dumps({"steps": steps, "seconds": time.time() - started}, indent=2))
    written = [args.out / n for n in ("checkpoint.zip", "best.zip", "curve.jsonl", "logs/progress.csv")]
    print(f"done: {steps:,} agent-steps; wrote {', '.join(str(p) for p in written if p.exists())}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
