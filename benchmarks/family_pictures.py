"""Draw the first held-out map of every procedural family at reset: ``family_<name>.png``
(a family whose groups have start cells of their own: once the last group is on the grid).

python benchmarks/family_pictures.py                 # into benchmarks/results
python benchmarks/family_pictures.py --out DIR
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import cellular_ants_env as ca
from cellular_ants_env.render.png import save_png
from cellular_ants_env.scenarios import FAMILIES


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=Path(__file__).parent / "results")
    parser.add_argument("--families", nargs="*", default=list(FAMILIES), choices=list(FAMILIES))
    args = parser.parse_args(argv)
    args.out.mkdir(parents=True, exist_ok=True)
    for name in args.families:
        scenario = f"{name}/{FAMILIES[name].heldout_seeds.start}"
        env = ca.parallel_env(scenario, render_mode="rgb_array")
        env.reset(seed=0)
        if env.scenario.group_starts:  # the later groups stand on their own starts: show them
            while env.world.t[0] < env.scenario.release_steps[-1]:
                env.step(dict.fromkeys(env.agents, 0))
        frame = env.render()
        assert frame is not None and not isinstance(frame, str)
        save_png(args.out / f"family_{name}.png", frame)
        print(f"{scenario} -> {args.out / f'family_{name}.png'}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
