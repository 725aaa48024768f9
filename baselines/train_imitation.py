"""Train a policy by imitating an expert (``pibt``): behaviour cloning, then DAgger rounds.

    python baselines/train_imitation.py --config baselines/imitation_config.json --seed 0 \\
        --out baselines/runs/imitation_seed0

The recipe of MAPF-GPT at our scale: a decentralised policy that reads only the robot's own
observation learns to choose the move the expert chooses. The expert is ``pibt`` (it decides
every robot's next cell from the state, so it labels any state, including those the learner
reaches on its own). Round 0 plays the expert on ``maps`` training maps of each family and
records, for every robot on the grid, its observation (the config's ``fields``), its action mask
and the expert's move. Each DAgger round then plays a mixture on fresh training maps (each
robot's move is the expert's with probability ``beta``, else the learner's), labels every state
with the expert's move, adds the samples to the data set and trains again on all of it. Training
is cross-entropy over the moves the mask allows (``MaskablePPO``'s actor network, so the result
is an SB3 checkpoint that the project's safe loader reads and that acts among allowed moves).

With ``"recurrent": {"hidden": H}`` in the config (``baselines/imitation_gru_config.json``) the
learner has a memory: an encoder layer, a GRU cell of ``H`` units and an action layer on both
(:mod:`cellular_ants_env.training.recurrent`). Each robot's samples form one sequence, read from
a zero memory at its release, as it acts; in the DAgger rounds each robot carries its memory
through the episode whoever chose its moves. Its checkpoint is a zip of plain arrays with
``"algorithm": "imitation_gru"`` beside it, which the same safe loader reads.

Only training seeds are played (``FAMILIES[f].train_seeds``, from ``--seed``'s offset); after each
round the policy is scored on validation maps (seeds 2,000,000 and up: in no evaluation suite),
appended to ``curve.jsonl`` and drawn to ``curve.png`` (with matplotlib). Writes
``OUT/checkpoint.zip`` and ``checkpoint.json`` (the config, the rounds, the samples, the
provenance) atomically after every round, the best round so far as ``best.zip`` and ``best.json``,
and ``OUT/data_round<k>.npz`` (the samples of round k, plain arrays). Needs the ``[train]`` extra.
"""

from __future__ import annotations

import argparse
import json
import multiprocessing
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt

#: One episode to play: (scenario name, policy seed, learner weights or None, beta); the weights
#: are an MLP's layers or a recurrent actor's arrays by name.
Job = tuple[str, int, "list[tuple[np.ndarray, np.ndarray]] | dict[str, np.ndarray] | None", float]


def learner_moves(
    weights: list[tuple[npt.NDArray[np.float32], npt.NDArray[np.float32]]],
    x: npt.NDArray[np.float32],
    masks: npt.NDArray[np.bool_],
) -> npt.NDArray[np.int64]:
    """The MLP's deterministic moves among the allowed ones (tanh between layers, numpy)."""
    h = x
    for k, (w, b) in enumerate(weights):
        h = h @ w.T + b
        if k < len(weights) - 1:
            h = np.tanh(h)
    h = np.where(masks, h, -np.inf)
    return np.argmax(h, axis=1).astype(np.int64)


def play(job: Job, fields: list[tuple[str, int]]) -> dict[str, Any]:
    """One episode of the mixture (``beta`` = 1: the expert alone): every on-grid robot's
    observation, mask and expert move, and the episode's metrics. The samples come robot by
    robot, each robot's in the order of its steps (``seq``: the robot's index in the episode),
    so a recurrent learner reads each robot's steps as one sequence. The learner is an MLP
    (``weights`` a list of layers) or a recurrent actor (a dict of its arrays; each robot keeps
    its memory through the episode, whoever chose its moves)."""
    import cellular_ants_env
    from cellular_ants_env.evaluation.protocol import ON_ARRIVAL
    from cellular_ants_env.planners import PIBTPolicy
    from cellular_ants_env.training.policy import RecurrentPolicy
    from cellular_ants_env.training.recurrent import RecurrentNetwork

    scenario, seed, weights, beta = job
    env = cellular_ants_env.parallel_env(scenario, on_arrival=ON_ARRIVAL)
    expert = PIBTPolicy(env, seed=seed)
    recurrent = None
    if isinstance(weights, dict):
        network = RecurrentNetwork("learner", weights, tuple(fields))
        recurrent = RecurrentPolicy(env, network=network)
    rng = np.random.default_rng(seed)
    columns = env.layout.columns(fields)
    waiting = env.layout.slices["waiting"]
    index = {a: k for k, a in enumerate(env.possible_agents)}
    observations, infos = env.reset(seed=0)
    expert.reset()
    xs, masks, labels, seqs = [], [], [], []
    while env.agents:
        agents = list(env.agents)
        labelled = expert.act({a: observations[a] for a in agents})
        obs = np.stack([observations[a] for a in agents])
        mask = np.stack([infos[a]["action_mask"] for a in agents]).astype(bool)
        label = np.array([labelled[a] for a in agents], dtype=np.int64)
        on_grid = obs[:, waiting][:, 0] == 0
        xs.append(obs[on_grid][:, columns])
        masks.append(mask[on_grid])
        labels.append(label[on_grid])
        seqs.append(np.array([index[a] for a in agents], dtype=np.int64)[on_grid])
        moves = label
        if recurrent is not None:
            chosen = recurrent.act({a: observations[a] for a in agents})  # every step: the memories move on
            if beta < 1.0:
                own = np.array([chosen[a] for a in agents], dtype=np.int64)
                moves = np.where(rng.random(len(agents)) < beta, label, own)
        elif weights is not None and beta < 1.0:
            own = learner_moves(weights, obs[:, columns], mask)
            moves = np.where(rng.random(len(agents)) < beta, label, own)
        observations, _, _, _, infos = env.step(dict(zip(agents, moves.tolist())))
    metrics = env.episode_metrics()
    seq = np.concatenate(seqs)
    order = np.argsort(seq, kind="stable")  # robot by robot, each in step order
    return {
        "x": np.concatenate(xs).astype(np.float32)[order],
        "mask": np.concatenate(masks)[order],
        "label": np.concatenate(labels)[order],
        "seq": seq[order],
        "success": float(metrics["success"]),
    }


def _play(args: tuple[Job, list[tuple[str, int]]]) -> dict[str, Any]:
    return play(*args)


def gather(jobs: list[Job], fields: list[tuple[str, int]], workers: int) -> dict[str, Any]:
    """The samples of ``jobs`` (in job order, whatever the number of workers) and the share of
    episodes with every robot home."""
    tasks = [(job, fields) for job in jobs]
    if workers > 1:
        with multiprocessing.get_context("spawn").Pool(workers) as pool:
            played = pool.map(_play, tasks, chunksize=4)
    else:
        played = [_play(t) for t in tasks]
    offsets = np.cumsum([0] + [int(p["seq"].max()) + 1 if len(p["seq"]) else 0 for p in played])
    return {
        "x": np.concatenate([p["x"] for p in played]),
        "mask": np.concatenate([p["mask"] for p in played]),
        "label": np.concatenate([p["label"] for p in played]),
        "seq": np.concatenate([p["seq"] + offsets[k] for k, p in enumerate(played)]),  # one id per robot and episode
        "success": float(np.mean([p["success"] for p in played])),
    }


def round_jobs(config: dict[str, Any], seed: int, round_k: int, weights: Any, beta: float) -> list[Job]:
    """Round ``round_k``'s episodes: ``maps`` fresh training maps of each family (a training run
    of seed s takes the block of training seeds from s * 10,000: runs of different seeds never
    share a map)."""
    from cellular_ants_env.scenarios import FAMILIES

    maps = int(config["maps"] if round_k == 0 else config["dagger"]["maps"])
    first = seed * 10_000 + round_k * 1_000
    jobs: list[Job] = []
    for family in config["families"]:
        seeds = FAMILIES[family].train_seeds
        for k in range(maps):
            jobs.append((f"{family}/{seeds[first + k]}", seed * 1_000_003 + round_k * 10_007 + k, weights, beta))
    return jobs


def actor_weights(model: Any) -> list[tuple[npt.NDArray[np.float32], npt.NDArray[np.float32]]]:
    """The actor's layers of an SB3 MLP policy as numpy arrays (hidden layers, then the moves)."""
    policy = model.policy
    layers = [m for m in policy.mlp_extractor.policy_net if hasattr(m, "weight")] + [policy.action_net]
    return [(m.weight.detach().numpy().copy(), m.bias.detach().numpy().copy()) for m in layers]


def fit(model: Any, data: dict[str, Any], train: dict[str, Any], seed: int) -> dict[str, float]:
    """Cross-entropy of the actor over the allowed moves on all of ``data``: ``epochs`` passes
    in shuffled batches. The mean loss and accuracy of the last pass."""
    import torch

    policy = model.policy
    params = list(policy.mlp_extractor.policy_net.parameters()) + list(policy.action_net.parameters())
    optimiser = torch.optim.Adam(params, lr=float(train["learning_rate"]))
    x = torch.as_tensor(data["x"])
    allowed = torch.as_tensor(data["mask"])
    y = torch.as_tensor(data["label"])
    gen = torch.Generator().manual_seed(seed)
    size = int(train["batch_size"])
    loss_sum = hits = 0.0
    for _ in range(int(train["epochs"])):
        order = torch.randperm(len(y), generator=gen)
        loss_sum = hits = 0.0
        for start in range(0, len(y), size):
            idx = order[start : start + size]
            logits = policy.action_net(policy.mlp_extractor.forward_actor(x[idx]))
            logits = logits.masked_fill(~allowed[idx], -1e9)
            loss = torch.nn.functional.cross_entropy(logits, y[idx])
            optimiser.zero_grad()
            loss.backward()
            optimiser.step()
            loss_sum += float(loss.detach()) * len(idx)
            hits += float((logits.argmax(dim=1) == y[idx]).sum())
    return {"loss": loss_sum / len(y), "accuracy": hits / len(y)}


def gru_actor(inputs: int, hidden: int) -> Any:
    """The recurrent learner as a torch module: ``forward`` maps ``(B, T, inputs)`` observation
    sequences to ``(B, T, moves)`` logits, the network of
    :class:`~cellular_ants_env.training.recurrent.RecurrentNetwork` (encoder, GRU, action layer
    on the encoding and the memory); ``arrays()`` gives its weights by that class's names."""
    import torch

    from cellular_ants_env.types import N_ACTIONS

    class GRUActor(torch.nn.Module):
        def __init__(self) -> None:
            super().__init__()
            self.encoder = torch.nn.Linear(inputs, hidden)
            self.gru = torch.nn.GRU(hidden, hidden, batch_first=True)
            self.action = torch.nn.Linear(2 * hidden, N_ACTIONS)

        def forward(self, x: Any) -> Any:
            e = torch.tanh(self.encoder(x))
            h, _ = self.gru(e)
            return self.action(torch.cat([e, h], dim=-1))

        def arrays(self) -> dict[str, npt.NDArray[np.float32]]:
            named = {
                "encoder_weight": self.encoder.weight,
                "encoder_bias": self.encoder.bias,
                "gru_weight_ih": self.gru.weight_ih_l0,
                "gru_weight_hh": self.gru.weight_hh_l0,
                "gru_bias_ih": self.gru.bias_ih_l0,
                "gru_bias_hh": self.gru.bias_hh_l0,
                "action_weight": self.action.weight,
                "action_bias": self.action.bias,
            }
            return {k: v.detach().numpy().astype(np.float32).copy() for k, v in named.items()}

    return GRUActor()


def sequence_batches(seq: npt.NDArray[np.int64], budget: int) -> list[npt.NDArray[np.int64]]:
    """The robots' sequences (runs of one ``seq`` id) in batches of about ``budget`` padded steps:
    sorted by length, so a batch pads little; each batch an array of (start, length) rows."""
    starts = np.flatnonzero(np.r_[True, seq[1:] != seq[:-1]])
    lengths = np.diff(np.r_[starts, len(seq)])
    order = np.argsort(lengths, kind="stable")
    batches: list[npt.NDArray[np.int64]] = []
    current: list[tuple[int, int]] = []
    for k in order:
        if current and (len(current) + 1) * lengths[k] > budget:
            batches.append(np.array(current, dtype=np.int64))
            current = []
        current.append((starts[k], lengths[k]))
    if current:
        batches.append(np.array(current, dtype=np.int64))
    return batches


def fit_recurrent(module: Any, data: dict[str, Any], train: dict[str, Any], seed: int) -> dict[str, float]:
    """Cross-entropy of the recurrent learner over the allowed moves, each robot's whole sequence
    read from a zero memory (as it acts): ``epochs`` passes over batches of about ``batch_size``
    padded steps, in shuffled order, gradients clipped to norm 1. The last pass's mean loss and
    accuracy per sample."""
    import torch

    optimiser = torch.optim.Adam(module.parameters(), lr=float(train["learning_rate"]))
    x = torch.as_tensor(data["x"])
    allowed = torch.as_tensor(data["mask"])
    y = torch.as_tensor(data["label"])
    batches = sequence_batches(data["seq"], int(train["batch_size"]))
    rng = np.random.default_rng(seed)
    loss_sum = hits = 0.0
    for _ in range(int(train["epochs"])):
        loss_sum = hits = 0.0
        for b in rng.permutation(len(batches)):
            starts, lengths = batches[b][:, 0], batches[b][:, 1]
            steps = np.arange(int(lengths.max()))
            valid = steps[None, :] < lengths[:, None]
            rows = torch.as_tensor(np.where(valid, starts[:, None] + steps[None, :], 0))
            keep = torch.as_tensor(valid)
            logits = module(x[rows])[keep]
            logits = logits.masked_fill(~allowed[rows][keep], -1e9)
            target = y[rows][keep]
            loss = torch.nn.functional.cross_entropy(logits, target)
            optimiser.zero_grad()
            loss.backward()
            torch.nn.utils.clip_grad_norm_(module.parameters(), 1.0)
            optimiser.step()
            loss_sum += float(loss.detach()) * len(target)
            hits += float((logits.argmax(dim=1) == target).sum())
    return {"loss": loss_sum / len(y), "accuracy": hits / len(y)}


def plot_rounds(history: list[dict[str, Any]], out: Path) -> tuple[str, ...]:
    """The rounds' validation curve drawn to ``out/curve.png`` (with matplotlib, the ``bench``
    extra; without it nothing is drawn): the names of the files written."""
    try:
        import matplotlib  # noqa: F401
    except ImportError:
        return ()
    from plot_curve import draw

    draw(history, out / "curve.png", out.name or "run")
    return ("curve.png",)


class MLPLearner:
    """The MLP learner: MaskablePPO's actor network, saved as an SB3 checkpoint."""

    algorithm = "imitation"

    def __init__(self, fields: list[tuple[str, int]], config: dict[str, Any], seed: int) -> None:
        from sb3_contrib import MaskablePPO
        from train_ppo import training_env

        spec = {"scenario": "rects", "n_envs": 1, "fields": config["fields"], "slot_swaps": True}
        spaces_env, _ = training_env(spec, 0)
        self.fields = fields
        self.model = MaskablePPO(
            "MlpPolicy", spaces_env, seed=seed, device="cpu", policy_kwargs={"net_arch": config["net_arch"]}
        )

    def weights(self) -> list[tuple[npt.NDArray[np.float32], npt.NDArray[np.float32]]]:
        """What the DAgger rounds play: the actor's layers."""
        return actor_weights(self.model)

    def fit(self, data: dict[str, Any], train: dict[str, Any], seed: int) -> dict[str, float]:
        return fit(self.model, data, train, seed)

    def policy(self, env: Any) -> Any:
        from cellular_ants_env.training.policy import PPOPolicy

        return PPOPolicy(env, model=self.model, fields=self.fields)

    def save(self, path: Path, meta: dict[str, Any]) -> None:
        from train_ppo import save_model

        save_model(self.model, path, meta)


class GRULearner:
    """The recurrent learner (:func:`gru_actor`), saved as a recurrent checkpoint."""

    def __init__(self, fields: list[tuple[str, int]], hidden: int) -> None:
        from cellular_ants_env.training.recurrent import ALGORITHM

        self.algorithm = ALGORITHM
        self.fields = fields
        self.module = gru_actor(sum(k for _, k in fields), hidden)

    def weights(self) -> dict[str, npt.NDArray[np.float32]]:
        """What the DAgger rounds play: the actor's arrays by name."""
        arrays: dict[str, npt.NDArray[np.float32]] = self.module.arrays()
        return arrays

    def fit(self, data: dict[str, Any], train: dict[str, Any], seed: int) -> dict[str, float]:
        return fit_recurrent(self.module, data, train, seed)

    def policy(self, env: Any) -> Any:
        from cellular_ants_env.training.policy import RecurrentPolicy
        from cellular_ants_env.training.recurrent import RecurrentNetwork

        return RecurrentPolicy(env, network=RecurrentNetwork("learner", self.weights(), tuple(self.fields)))

    def save(self, path: Path, meta: dict[str, Any]) -> None:
        from cellular_ants_env.files import write_text
        from cellular_ants_env.training.recurrent import write_recurrent

        write_recurrent(path, self.weights())
        write_text(path.with_suffix(".json"), json.dumps(meta, indent=2, sort_keys=True))


def validation_score(entry: dict[str, Any]) -> tuple[float, float, float]:
    """How a round's validation entry ranks (the best is saved as ``best.zip``, the shipped
    checkpoint): robots home, then all home, then fewer refused moves."""
    return (entry["robots_home"], entry["success"], -entry["collisions"])


def rounds_table(curves: dict[int, list[dict[str, Any]]]) -> str:
    """Each training seed's rounds (``curve.jsonl`` entries), the shipped one in bold; minutes
    since the run started (the docs make theirs from ``benchmarks/results/imitation_curves``)."""
    lines = [
        "| seed | round (beta) | samples | train accuracy | validation all home | robots home "
        "| refused moves | minutes |",
        "|---|---|---:|---:|---:|---:|---:|---:|",
    ]
    for seed, entries in sorted(curves.items()):
        best = max(range(len(entries)), key=lambda k: validation_score(entries[k]))
        for k, e in enumerate(entries):
            name = f"{e['round']} ({e['beta']})"
            shown = f"**{name}, shipped**" if k == best else name
            lines.append(
                f"| {seed} | {shown} | {e['samples'] / 1e6:.2f}M | {e['accuracy']:.2f} | {e['success']:.2f} "
                f"| {e['robots_home']:.2f} | {e['collisions']:.1f} | {e['seconds'] / 60:.1f} |"
            )
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--config", type=Path, default=Path(__file__).with_name("imitation_config.json"))
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--out", type=Path, default=Path("baselines/runs/imitation"))
    parser.add_argument("--workers", type=int, default=2, help="processes playing episodes (default 2)")
    parser.add_argument("--threads", type=int, default=1, help="torch threads (default 1)")
    args = parser.parse_args(argv)
    config = json.loads(args.config.read_text())
    check_config(config, parser)

    import torch

    from cellular_ants_env.evaluation.episode import provenance
    from cellular_ants_env.layout import FIELD_SIZES

    sys.path.insert(0, str(Path(__file__).parent))
    from train_ppo import eval_families, evaluate_maps

    torch.set_num_threads(args.threads)
    torch.manual_seed(args.seed)
    args.out.mkdir(parents=True, exist_ok=True)
    sizes = dict(FIELD_SIZES)
    fields = [(name, sizes[name]) for name in config["fields"]]
    recurrent = config.get("recurrent")
    learner: MLPLearner | GRULearner = (
        GRULearner(fields, int(recurrent["hidden"])) if recurrent else MLPLearner(fields, config, args.seed)
    )
    betas = [1.0, *config["dagger"]["betas"]]
    data: dict[str, Any] | None = None
    started = time.time()
    history = []
    best: tuple[float, float, float] | None = None
    plotted: tuple[str, ...] = ()
    for k, beta in enumerate(betas):
        weights = None if k == 0 else learner.weights()
        t0 = time.time()
        new = gather(round_jobs(config, args.seed, k, weights, beta), fields, args.workers)
        np.savez_compressed(
            args.out / f"data_round{k}.npz", x=new["x"], mask=new["mask"], label=new["label"], seq=new["seq"]
        )
        played = time.time() - t0
        if data is None:
            data = {key: new[key] for key in ("x", "mask", "label", "seq")}
        else:
            new["seq"] = new["seq"] + int(data["seq"].max()) + 1  # a robot's sequence is one round's
            data = {key: np.concatenate([data[key], new[key]]) for key in ("x", "mask", "label", "seq")}
        t1 = time.time()
        fitted = learner.fit(data, config["train"], args.seed * 100 + k)
        trained = time.time() - t1
        scores = evaluate_maps(
            None, eval_families(config), int(config["eval"]["maps"]), fields, make_policy=learner.policy
        )
        entry = {
            "round": k,
            "beta": beta,
            "mixture_success": new["success"],
            "samples": len(data["label"]),
            "seconds_playing": played,
            "seconds_training": trained,
            "seconds": time.time() - started,
            **fitted,
            **scores,
        }
        history.append(entry)
        with open(args.out / "curve.jsonl", "a") as handle:
            handle.write(json.dumps(entry) + "\n")
        summary = {m: round(entry[m], 3) for m in ("mixture_success", "loss", "accuracy", "success", "robots_home")}
        print(f"round {k} (beta {beta}): {entry['samples']:,} samples, {summary}", flush=True)
        plotted = plot_rounds(history, args.out)
        meta = {
            "config": config,
            "seed": args.seed,
            "rounds": k + 1,
            "samples": len(data["label"]),
            "observation_layout": [list(f) for f in fields],
            "algorithm": learner.algorithm,
            "expert": config["expert"],
            "history": history,
            **provenance(),
        }
        learner.save(args.out / "checkpoint.zip", meta)
        score = validation_score(entry)
        if best is None or score > best:  # chosen on validation maps, which no suite holds
            best = score
            learner.save(args.out / "best.zip", {**meta, "eval": scores})
    names = ("checkpoint.zip", "checkpoint.json", "best.zip", "best.json", "curve.jsonl", *plotted)
    written = ", ".join(str(args.out / n) for n in names)
    print(f"done in {time.time() - started:.0f} s; wrote {written}")
    return 0


def check_config(config: dict[str, Any], parser: argparse.ArgumentParser) -> None:
    """Refuse a config naming unknown families or fields, or an expert other than ``pibt``."""
    from cellular_ants_env.layout import FIELD_SIZES
    from cellular_ants_env.scenarios import FAMILIES

    unknown = [f for f in config.get("families", []) if f not in FAMILIES or not FAMILIES[f].trainable]
    if unknown or not config.get("families"):
        trainable = sorted(f for f in FAMILIES if FAMILIES[f].trainable)
        parser.error(f"families: {unknown or 'none given'} are not trainable families; allowed: {', '.join(trainable)}")
    sizes = dict(FIELD_SIZES)
    bad = [f for f in config.get("fields", []) if f not in sizes]
    if bad or not config.get("fields"):
        parser.error(f"fields: unknown observation field(s) {bad or 'none given'}; allowed: {', '.join(sizes)}")
    if config.get("expert") != "pibt":
        parser.error(f"expert: only 'pibt' labels any state; got {config.get('expert')!r}")
    betas = config.get("dagger", {}).get("betas", [])
    if not all(isinstance(b, (int, float)) and 0 <= b <= 1 for b in betas):
        parser.error(f"dagger.betas must be numbers in 0..1, got {betas}")
    recurrent = config.get("recurrent")
    if recurrent is not None:
        hidden = recurrent.get("hidden") if isinstance(recurrent, dict) else None
        if type(hidden) is not int or not 1 <= hidden <= 1024 or set(recurrent) != {"hidden"}:
            parser.error(f'recurrent must be {{"hidden": an integer in 1..1024}}, got {recurrent!r}')


if __name__ == "__main__":
    sys.exit(main())
