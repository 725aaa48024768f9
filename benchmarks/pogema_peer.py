"""The peer a user would pick instead: POGEMA's PettingZoo wrapper, timed in its own virtualenv.

POGEMA pins an older gymnasium (0.28) and numpy than ours, so it cannot live in our
environment: this script makes a virtualenv for it (once, by default under
``~/.cache/cellular-ants/pogema-venv``), installs ``pogema`` there and times its
``pogema.integrations.pettingzoo.parallel_env`` with random actions in a subprocess: the same
loop as ours (a dict of actions in, five dicts out, a reset when every agent is gone).
``benchmarks/throughput.py`` calls :func:`measure` so both are measured in one run. With
``loop="fresh"`` the loop is one a user writes instead: a new action dict drawn with
``rng.integers`` every step, an episode long enough that no reset falls inside it.

    python benchmarks/pogema_peer.py             # prints a table and the JSON

Cases (3x3 observations, ``obs_radius=1``, as our Moore neighbourhood):
``paper_size``: 10 agents on a 21 x 25 grid (our ``paper_rect``), 10% obstacles;
``open_256x256_r1000``: 1,000 agents on an open 256 x 256 grid (our ``open_256x256_r1000``).
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import venv
from pathlib import Path
from typing import Any

POGEMA = "pogema==1.4.0"
DEFAULT_VENV = Path(os.environ.get("XDG_CACHE_HOME", Path.home() / ".cache")) / "cellular-ants" / "pogema-venv"
#: case name -> GridConfig fields
CASES: dict[str, dict[str, Any]] = {
    "paper_size": {"width": 25, "height": 21, "num_agents": 10, "density": 0.1},
    "open_256x256_r1000": {"width": 256, "height": 256, "num_agents": 1000, "density": 0.0},
}

#: steps per repeat of each case in a full run (a quick one takes a tenth)
STEPS: dict[str, int] = {"paper_size": 20_000, "open_256x256_r1000": 300}


def steps(quick: bool) -> dict[str, int]:
    """Steps per repeat of each case: :data:`STEPS`, a tenth of them when ``quick``."""
    return {case: n // (10 if quick else 1) for case, n in STEPS.items()}


# Runs inside POGEMA's virtualenv: reads {"cases": {...}, "steps": {...}, "repeats": R} on argv[1],
# prints {case: [seconds per env step, one per repeat]}.
_TIMER = r"""
import json, sys, time
import numpy as np
from pogema import GridConfig
from pogema.integrations.pettingzoo import parallel_env

spec = json.loads(sys.argv[1])
fresh = spec.get("loop", "pool") == "fresh"
out = {}
for name, fields in spec["cases"].items():
    steps = spec["steps"][name]
    length = 2 * steps + 2 if fresh else 256  # fresh: no reset inside the timed steps
    env = parallel_env(GridConfig(obs_radius=1, max_episode_steps=length, seed=0, on_target="nothing", **fields))
    env.reset(seed=0)
    rng = np.random.default_rng(0)
    agents = env.possible_agents
    rows = rng.integers(0, 5, size=(64, len(agents))).tolist()
    pool = [dict(zip(agents, row)) for row in rows]
    times = []
    for r in range(spec["repeats"] + 1):  # the first is a warm-up
        if fresh:
            env.reset(seed=r)
        start = time.perf_counter()
        for k in range(steps):
            if fresh:
                env.step(dict(zip(agents, rng.integers(0, 5, len(agents)).tolist())))
                continue
            if not env.agents:
                env.reset()
            env.step(pool[k % 64])
        times.append((time.perf_counter() - start) / steps)
    out[name] = times[1:]
print(json.dumps(out))
"""


def ensure_venv(path: Path = DEFAULT_VENV) -> Path:
    """The Python of a virtualenv holding POGEMA at ``path`` (made and filled on first use)."""
    python = path / "bin" / "python"
    if not python.exists():
        print(f"making a virtualenv for POGEMA at {path} (once)", file=sys.stderr)
        venv.create(path, with_pip=True)
    check = subprocess.run([str(python), "-c", "import pogema"], capture_output=True)
    if check.returncode != 0:
        subprocess.run([str(python), "-m", "pip", "install", "-q", POGEMA], check=True)
    return python


def measure(
    steps: dict[str, int], repeats: int, path: Path = DEFAULT_VENV, loop: str = "pool"
) -> dict[str, list[float]]:
    """Seconds per env step of POGEMA for each case of ``steps`` (case -> steps per repeat);
    ``loop``: ``"pool"`` (the loop of ``speed.api_seconds_per_step``) or ``"fresh"`` (that of
    ``speed.user_loop_seconds_per_step``)."""
    if loop not in ("pool", "fresh"):
        raise ValueError(f"loop must be one of 'pool', 'fresh'; got {loop!r}")
    unknown = set(steps) - set(CASES)
    if unknown:
        raise ValueError(f"unknown POGEMA case(s) {sorted(unknown)}; allowed: {', '.join(CASES)}")
    python = ensure_venv(path)
    spec = {"cases": {k: CASES[k] for k in steps}, "steps": steps, "repeats": repeats, "loop": loop}
    env = {**os.environ, "OMP_NUM_THREADS": "1", "PYTHONHASHSEED": "0"}
    done = subprocess.run(
        [str(python), "-c", _TIMER, json.dumps(spec)], capture_output=True, text=True, check=True, env=env
    )
    result: dict[str, list[float]] = json.loads(done.stdout.strip().splitlines()[-1])
    return result


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--venv", type=Path, default=DEFAULT_VENV, help=f"POGEMA's virtualenv (default {DEFAULT_VENV})")
    parser.add_argument("--repeats", type=int, default=5)
    parser.add_argument("--quick", action="store_true", help="fewer steps")
    args = parser.parse_args(argv)
    times = measure(steps(args.quick), args.repeats, args.venv)
    print("| case | agents | us per env step (median) | env-steps/s | agent-steps/s |")
    print("|---|---:|---:|---:|---:|")
    for name, ts in times.items():
        med = sorted(ts)[len(ts) // 2]
        agents = CASES[name]["num_agents"]
        print(f"| {name} | {agents} | {med * 1e6:.1f} | {1 / med:,.0f} | {agents / med:,.0f} |")
    print(json.dumps(times))
    return 0


if __name__ == "__main__":
    sys.exit(main())
