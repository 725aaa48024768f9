"""Training helpers for stable-baselines3 (the ``train`` extra); imported lazily.

``from cellular_ants_env.training.vec_env import CellularAntsVecEnv`` needs stable-baselines3.
"""
