"""Replay pages: their size and how fast a browser draws them.

``python benchmarks/replay.py`` plays episodes into HTML replays (``cellular_ants_env.render.replay``)
and, when headless Chromium is installed (Debian's ``chromium``), opens each page and has it draw
every frame once as fast as it can (``render.browser.Page``): frames a second, median of 3.
Writes ``benchmarks/results/replay.json`` and prints its table (``markdown``; the docs make theirs
from the JSON). Targets: a 1,000-robot, 500-step episode under 10 MB, drawn at 30 frames a
second or more.
"""

from __future__ import annotations

import argparse
import json
import subprocess
import tempfile
import time
from pathlib import Path
from typing import Any

import numpy as np

import cellular_ants_env
from cellular_ants_env.evaluation.episode import policy_factory
from cellular_ants_env.files import write_text
from cellular_ants_env.render.browser import Page, find_chromium
from cellular_ants_env.rollout import replay_episode
from cellular_ants_env.speed import machine

RESULTS = Path(__file__).resolve().parent / "results"
CASES = (("paper_dynamic", "ca_rules"), ("open_256x256_r1000", "ca_rules"), ("open_256x256_r1000", "random"))


#: Draws every frame once, in order, and gives the frames drawn a second.
DRAW_ALL = (
    "(() => { const t0 = performance.now(); for (let t = 0; t < replay.frames; t++) replay.draw(t);"
    " return replay.frames / ((performance.now() - t0) / 1000); })()"
)


def page_fps(chrome: str, page: Path, repeats: int = 3) -> float:
    """The median, over ``repeats``, of the frames a second headless Chromium draws the page at
    (every frame once, as fast as it can), in a 1,200 x 800 viewport."""
    with Page(chromium=chrome) as tab:
        tab.open(page)
        tab.wait_for("document.body.dataset.ready === '1'")
        rates = [float(tab.evaluate(DRAW_ALL)) for _ in range(repeats)]
        if tab.errors:
            raise RuntimeError(f"{page}: the page logged errors: {tab.errors}")
    return float(np.median(rates))


def measure(scenario: str, policy: str, seed: int, chrome: str | None, folder: Path) -> dict[str, Any]:
    env = cellular_ants_env.parallel_env(scenario)
    start = time.perf_counter()
    recorder, record = replay_episode(env, policy_factory(policy)(env, seed=seed), seed)
    played = time.perf_counter() - start
    start = time.perf_counter()
    page = recorder.save(folder / f"{scenario}_{policy}.html", record.metrics)
    written = time.perf_counter() - start
    return {
        "scenario": scenario,
        "policy": policy,
        "seed": seed,
        "robots": recorder.data()["robots"],
        "cells": env.scenario.height * env.scenario.width,
        "frames": recorder.frames,
        "bytes": page.stat().st_size,
        "play_and_record_s": played,
        "write_s": written,
        "browser_fps": page_fps(chrome, page) if chrome else None,
    }


def markdown(result: dict[str, Any]) -> str:
    """The table of ``replay.json``'s rows."""
    lines = [
        f"Replay pages ({result['machine']['browser'] or 'no browser'}, load {result['machine']['load']:.1f}):",
        "",
        "| scenario | policy | robots | frames | MB | browser frames/s |",
        "|---|---|---:|---:|---:|---:|",
    ]
    for r in result["replays"]:
        fps = "-" if r["browser_fps"] is None else f"{r['browser_fps']:.0f}"
        lines.append(
            f"| {r['scenario']} | {r['policy']} | {r['robots']} | {r['frames']} | {r['bytes'] / 1e6:.2f} | {fps} |"
        )
    return "\n".join(lines) + "\n"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--keep", type=Path, help="keep the pages in this folder")
    args = parser.parse_args()
    chrome = find_chromium()
    with tempfile.TemporaryDirectory() as tmp:
        folder = args.keep or Path(tmp)
        folder.mkdir(parents=True, exist_ok=True)
        rows = [measure(scenario, policy, args.seed, chrome, folder) for scenario, policy in CASES]
    version = None
    if chrome:
        version = subprocess.run([chrome, "--version"], capture_output=True, text=True, check=False).stdout.strip()
    result = {
        "machine": {**machine(), "browser": version},
        "date": time.strftime("%Y-%m-%d %H:%M:%S"),
        "replays": rows,
    }
    write_text(RESULTS / "replay.json", json.dumps(result, indent=1) + "\n")
    print(markdown(result), end="")
    if chrome is None:
        print("no headless Chromium found (apt-get install chromium): frames a second not measured")


if __name__ == "__main__":
    main()
