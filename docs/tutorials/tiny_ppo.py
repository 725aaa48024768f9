"""Train a tiny PPO.

`CellularAntsVecEnv` is a Stable-Baselines3 `VecEnv` over many envs at once, one slot per
robot, with the action masks MaskablePPO reads. A few thousand steps on the paper's map take
seconds on one core; the shipped baselines train for millions (see the learned baselines).
Needs the `train` extra (install torch first, see getting started).
"""

import torch
from stable_baselines3 import PPO

from cellular_ants_env.training.vec_env import CellularAntsVecEnv

torch.set_num_threads(1)
venv = CellularAntsVecEnv("paper_rect", n_envs=4, seed=0)
model = PPO("MlpPolicy", venv, n_steps=64, batch_size=256, seed=0, verbose=0, device="cpu")
model.learn(total_timesteps=5_000)
print(f"trained {model.num_timesteps} agent-steps on {venv.num_envs} robot slots")
venv.close()
