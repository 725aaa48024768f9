"""Watch an episode: a replay page.

`ReplayRecorder` keeps what the world shows after the reset and after every step and writes one
self-contained HTML page (no server, no network) that plays, pauses and scrubs the episode.
`cellular-ants replay LOG --index K` does the same for a logged episode. The page written
here is [embedded below](#the-page).
"""

from pathlib import Path

import cellular_ants_env
from cellular_ants_env.policies import CARulePolicy
from cellular_ants_env.render.replay import ReplayRecorder

env = cellular_ants_env.parallel_env("paper_dynamic")
policy = CARulePolicy(env, seed=0)
recorder = ReplayRecorder(env)
observations, infos = env.reset(seed=0)
policy.reset()
recorder.capture(infos)
while env.agents:
    observations, rewards, terminations, truncations, infos = env.step(policy.act(observations))
    recorder.capture(infos)
page = recorder.save(Path("paper_dynamic_replay.html"))
print(f"{recorder.frames} frames, {page.stat().st_size:,} bytes -> {page}")
