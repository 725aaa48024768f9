"""Roll out in TorchRL.

TorchRL's `PettingZooWrapper` takes the ParallelEnv as it is, with default arguments: one group,
`robot`, whose infos and action mask become specs. Here the CA rules drive a rollout to the
episode's end through TorchRL's own loop. Needs the `integrations` extra (TorchRL 0.15).
"""

import warnings

import torch
from torchrl.envs import PettingZooWrapper
from torchrl.envs.utils import check_env_specs

import cellular_ants_env
from cellular_ants_env.policies import CARulePolicy

# the info arrays are read-only on purpose (shared between agents and steps); torch says so once
warnings.filterwarnings("ignore", "The given NumPy array is not writable")
torch.set_num_threads(1)
base = cellular_ants_env.parallel_env("paper_rect")
env = PettingZooWrapper(env=base)
check_env_specs(env)
rules = CARulePolicy(base, seed=0)


def act(td):
    td["robot", "action"] = torch.as_tensor(rules.act_batch(td["robot", "observation"].numpy()))
    return td


rollout = env.rollout(max_steps=500, policy=act, break_when_any_done=True)
print("rollout batch size:", tuple(rollout.batch_size))
print("observation spec:", tuple(env.observation_spec["robot", "observation"].shape))
print("all home:", base.episode_metrics()["success"])
