"""A CA episode, step by step.

The paper's rectangle map with the CA-rule policy, the reference scripted agent: it reads only
each robot's observation (its Moore neighbourhood and what it can know locally). The loop is
PettingZoo's; `episode_metrics()` sums the episode up.
"""

import cellular_ants_env
from cellular_ants_env.policies import CARulePolicy

env = cellular_ants_env.parallel_env("paper_rect")
policy = CARulePolicy(env, seed=0)
observations, infos = env.reset(seed=0)
policy.reset()
steps = 0
while env.agents:
    actions = policy.act(observations)
    observations, rewards, terminations, truncations, infos = env.step(actions)
    steps += 1
    if steps % 10 == 0:
        home = sum(info["arrived"] for info in infos.values())
        print(f"step {steps:3d}: {home:2d} of {len(env.possible_agents)} robots home")
metrics = env.episode_metrics()
print({k: round(v, 3) if isinstance(v, float) else v for k, v in metrics.items()})
