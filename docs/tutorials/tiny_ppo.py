"""Train a tiny PPO, and rank your checkpoint.

`CellularAntsVecEnv` is a Stable-Baselines3 `VecEnv` over many envs at once, one slot per
robot, with the action masks MaskablePPO reads. A few thousand steps on the paper's map take
seconds on one core; the shipped baselines train for millions (see the learned baselines).
Then the checkpoint is ranked as any policy is. Needs the `train` extra (install torch first,
see getting started).
"""

import json
from pathlib import Path

import torch
from stable_baselines3 import PPO

from cellular_ants_env.evaluation.runner import evaluate
from cellular_ants_env.layout import FIELD_SIZES
from cellular_ants_env.training.vec_env import CellularAntsVecEnv

torch.set_num_threads(1)
venv = CellularAntsVecEnv("paper_rect", n_envs=4, seed=0)
model = PPO("MlpPolicy", venv, n_steps=64, batch_size=256, seed=0, verbose=0, device="cpu")
model.learn(total_timesteps=5_000)
print(f"trained {model.num_timesteps} agent-steps on {venv.num_envs} robot slots")
venv.close()

# rank it: an SB3 zip is a policy, `checkpoint:PATH`, read without unpickling (see security);
# the .json beside it says which observation fields the network reads
model.save("tiny_ppo.zip")
Path("tiny_ppo.json").write_text(json.dumps({"algorithm": "ppo", "observation_layout": FIELD_SIZES}))
records = evaluate("checkpoint:tiny_ppo.zip", ["paper_rect"], seeds=range(3))
print("all home:", [r["metrics"]["success"] for r in records])
print("refused moves:", [r["metrics"]["collisions"] for r in records])
