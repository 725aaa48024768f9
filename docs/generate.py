"""The generated part of the documentation site, from the code and ``benchmarks/results``.

Pure functions that return page text (the MkDocs hook, ``docs/hooks.py``, hands them to the
build; the tests call them too):

* ``include_tables``: a page's ``<!-- table: benchmarks/results/FILE [K] -->`` markers replaced
  by the K-th table (default the first) of that file, as the benchmark script wrote it;
* ``env_card``: a page per preset and per family: picture, sizes, robots and groups, the
  observation fields (from ``ObservationLayout`` and the observation space), actions, rewards
  and their weights, episode end, metrics, the registered id and the leaderboard's rows for
  the suites that hold it (from ``LEADERBOARD.csv``);
* ``tutorial_page``: a tutorial script and what it printed when the build ran it.
"""

from __future__ import annotations

import csv
import dataclasses
import functools
import io
import json
import re
import textwrap
from pathlib import Path
from typing import Any

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
RESULTS = ROOT / "benchmarks" / "results"
#: Results pages the site serves as they are (under ``results/``).
RESULT_PAGES = ("LEADERBOARD.md", "LEADERBOARD_v3.md", "LEADERBOARD_improvement.md")
MARKER = re.compile(
    r"<!-- table: (benchmarks/results/(?:[\w.\-]+\.(?:md|json)|imitation(?:_gru)?_curves|LEADERBOARD\.csv))"
    r"(?: (\w+))? -->"
)
#: A JSON result -> (the benchmark script, its function that makes the table from the JSON).
JSON_TABLES = {
    "physics_speed.json": ("physics", "speed_table"),
    "replay.json": ("replay", "markdown"),
    "throughput.json": ("throughput", "tables"),
    "ray_evaluation.json": ("ray_evaluation", "table"),
    "rllib_throughput.json": ("rllib_throughput", "table"),
    "interop_throughput.json": ("interop_throughput", "table"),
    "policy_speed.json": ("policy_speed", "table"),
    "learned_baselines.json": ("learned_baselines", "tables"),
    "aec_throughput.json": ("aec_throughput", "table"),
    "vec_throughput.json": ("vec_throughput", "table"),
    "ca_ablation_training.json": ("ca_ablation", "table"),
    "ca_ablation_heldout.json": ("ca_ablation", "table"),
    "physics_drive.json": ("physics", "drive_tables"),
}


@functools.cache
def benchmark_module(name: str) -> Any:
    """``benchmarks/NAME.py`` as a module (its table functions are pure)."""
    import importlib.util
    import sys

    script = (ROOT / "benchmarks" / f"{name}.py").resolve()
    folder = str(script.parent)
    spec = importlib.util.spec_from_file_location(f"benchmark_{script.stem}", script)
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    sys.path.insert(0, folder)  # a script imports its sibling modules (throughput: pogema_peer)
    try:
        spec.loader.exec_module(module)
    finally:
        sys.path.remove(folder)
    return module


def result_text(path: Path) -> str:
    """A results file as text: a markdown file as it is, a JSON file as its table (the imitation
    runs' curves as their rounds' table)."""
    if path.suffix == ".md":
        return path.read_text()
    if path.name in ("imitation_curves", "imitation_gru_curves"):
        curves = {
            int(p.stem.removeprefix("seed")): [json.loads(x) for x in p.read_text().splitlines() if x.strip()]
            for p in sorted(path.glob("seed*.jsonl"))
        }
        return str(benchmark_module("../baselines/train_imitation").rounds_table(curves))
    if path.name not in JSON_TABLES:
        raise ValueError(f"no table is made from {path.name}; known: {', '.join(JSON_TABLES)}")
    script, function = JSON_TABLES[path.name]
    return str(getattr(benchmark_module(script), function)(json.loads(path.read_text())))


def tables(text: str) -> list[list[str]]:
    """The markdown tables of ``text``, each as its lines (header, rule, rows)."""
    found: list[list[str]] = []
    current: list[str] = []
    for line in text.splitlines():
        if line.startswith("|"):
            current.append(line)
        elif current:
            found.append(current)
            current = []
    if current:
        found.append(current)
    return [t for t in found if len(t) >= 2 and t[1].startswith("|--")]


def include_tables(markdown: str, depth: int = 0) -> str:
    """``markdown`` with each table marker replaced by that table; pictures the table links
    (beside its file) point into the site's ``results/`` folder (``depth`` folders down)."""

    def replace(match: re.Match[str]) -> str:
        path = ROOT / match.group(1)
        if not path.exists():
            raise ValueError(f"table marker {match.group(0)!r}: no file {path}")
        if path.name == "LEADERBOARD.csv":  # a table made of the leaderboard's rows, by name
            name = match.group(2) or ""
            if name not in LEADERBOARD_TABLES:
                raise ValueError(
                    f"table marker {match.group(0)!r}: tables of LEADERBOARD.csv: {', '.join(LEADERBOARD_TABLES)}"
                )
            return "\n" + LEADERBOARD_TABLES[name](_leaderboard_rows()) + "\n"
        found = tables(result_text(path))
        index = int(match.group(2) or 1)
        if not 1 <= index <= len(found):
            raise ValueError(f"table marker {match.group(0)!r}: {path.name} has {len(found)} table(s)")
        prefix = "../" * depth + "results/"
        lines = [
            re.sub(r"\]\((?!https?:|/|\.\./|results/)([\w.\-]+\.(?:png|md|html))\)", rf"]({prefix}\1)", x)
            for x in found[index - 1]
        ]
        return "\n" + "\n".join(lines) + "\n"  # a table needs a blank line above it in Markdown

    return MARKER.sub(replace, markdown)


def _leaderboard_rows() -> list[dict[str, str]]:
    path = RESULTS / "LEADERBOARD.csv"
    return list(csv.DictReader(io.StringIO(path.read_text()))) if path.is_file() else []


def _suites_holding(name: str) -> list[str]:
    from cellular_ants_env.evaluation.protocol import suites

    return [s.name for s in suites(False) if any(sc.split("/")[0] == name for sc, _ in s.episodes)]


def imitation_versus(rows: list[dict[str, str]]) -> str:
    """Every grid suite of protocol 4: the CA rules' all home / refused moves, each imitation
    baseline's (the MLP's, the GRU's) all home [interval] (each seed's) / refused moves,
    MaskablePPO's all home."""
    from cellular_ants_env.evaluation.protocol import suites

    by = {(r["policy"], r["suite"]): r for r in rows}

    def learned(row: dict[str, str] | None) -> str:
        if row is None:
            return "-"
        seeds = ", ".join(f"{float(v):.2f}" for v in row["success_rate_by_seed"].split())
        return (
            f"{float(row['success_rate']):.2f} [{float(row['success_low']):.2f}-{float(row['success_high']):.2f}] "
            f"({seeds}) / {float(row['collisions_mean']):.1f}"
        )

    lines = ["| suite | CA rules | imitation (MLP) | imitation (GRU) | MaskablePPO |", "|---|---|---|---|---|"]
    for suite in suites(False):
        ca, mlp, gru, masked = (
            by.get((p, suite.name)) for p in ("ca_rules", "imitation", "imitation_gru", "maskable_ppo")
        )
        if suite.backend != "grid" or ca is None or (mlp is None and gru is None):
            continue
        name = f"{suite.name} (ood)" if suite.ood else suite.name
        shown = f"{float(masked['success_rate']):.2f}" if masked else "-"
        lines.append(
            f"| {name} | {float(ca['success_rate']):.2f} / {float(ca['collisions_mean']):.1f} "
            f"| {learned(mlp)} | {learned(gru)} | {shown} |"
        )
    return "\n".join(lines)


#: Tables made of LEADERBOARD.csv's rows, by the name a marker gives.
LEADERBOARD_TABLES = {"imitation": imitation_versus}


def card_names() -> list[str]:
    """Every preset and every family: a card each."""
    import cellular_ants_env as ca

    return [*ca.PRESETS, *ca.FAMILIES]


def _picture(env: Any) -> bytes:
    """The env's map after ``reset(seed=0)``, as PNG bytes."""
    from cellular_ants_env.render.png import png_bytes

    env.reset(seed=0)
    frame = env.render()
    assert isinstance(frame, np.ndarray)
    return png_bytes(frame)


def env_card(name: str) -> tuple[str, bytes]:
    """The card of preset or family ``name`` (markdown) and its picture (PNG bytes)."""
    import cellular_ants_env as ca
    from cellular_ants_env.scenarios import TRAIN_SEEDS

    family = ca.FAMILIES.get(name)
    seed = None if family is None else (TRAIN_SEEDS.start if family.trainable else family.heldout_seeds.start)
    scenario_name = name if family is None else f"{name}/{seed}"
    env = ca.parallel_env(scenario_name, render_mode="rgb_array")
    scenario = env.scenario
    space = env.observation_space(env.possible_agents[0])
    low, high = np.asarray(space.low), np.asarray(space.high)
    kind = "preset" if family is None else "family"
    about = scenario.description if family is None else family.description
    lines = [f"# {name}", "", f"*{kind}*: {about}", "", f"![{name}](../results/card_{name}.png)", ""]
    if family is not None:
        lines += [
            f"A family draws a new map for every seed; the picture and the sizes below are of "
            f"`{scenario_name}` ("
            + (
                "a training map)."
                if family.trainable
                else "its first held-out map: an out-of-distribution kind has no training maps)."
            ),
            "",
        ]
    env_id = f"cellular_ants/{name}-v4"
    facts = [
        ("registered id", f"`{env_id}`" if env_id in ca.ENV_IDS else "not registered (maps differ in size)"),
        ("grid", f"{scenario.height} x {scenario.width} cells"),
        ("robots", f"{len(env.possible_agents)} ({scenario.n_groups} groups of {scenario.group_size})"),
        ("pheromone levels", str(scenario.levels)),
        ("evaporation period", f"{scenario.evaporation_period} steps"),
        ("release interval", f"{scenario.release_interval} steps"),
        ("moving obstacles", str(len(scenario.moving_obstacles))),
        ("episode end", f"every robot home (termination) or {scenario.max_steps} steps (truncation)"),
    ]
    lines += ["| | |", "|---|---|", *(f"| {k} | {v} |" for k, v in facts), ""]
    lines += [
        "## Observation",
        "",
        f'A `Box` of {space.shape[0]} float32 values per robot (`observation_format="dict"` adds '
        "the action mask); the fields of `ObservationLayout`:",
        "",
        "| field | indices | size | low | high |",
        "|---|---|---:|---:|---:|",
    ]
    for field, part in env.layout.slices.items():
        lo, hi = low[part], high[part]
        lines.append(
            f"| `{field}` | {part.start}-{part.stop - 1} | {part.stop - part.start} | {lo.min():g} | {hi.max():g} |"
        )
    lines += ["", "## Actions", "", "`Discrete(9)`:", "", "| action | move (row, column) |", "|---:|---|"]
    lines += [f"| {a} | {n} {tuple(int(v) for v in ca.MOVES[a])} |" for a, n in enumerate(ca.ACTION_NAMES)]
    formula = textwrap.dedent((ca.RewardWeights.__doc__ or "").split("\n\n")[1]).strip().replace("``", "")
    lines += [
        "",
        "## Rewards",
        "",
        "Per robot and step:",
        "",
        f"```text\n{formula}\n```",
        "",
        "| weight | default |",
        "|---|---:|",
    ]
    lines += [f"| `{f.name}` | {f.default} |" for f in dataclasses.fields(ca.RewardWeights)]
    lines += ["", "## Episode metrics", "", ", ".join(f"`{m}`" for m in ca.EPISODE_METRICS) + "."]
    holding = _suites_holding(name)
    rows = sorted((r for r in _leaderboard_rows() if r["suite"] in holding), key=lambda r: (r["suite"], r["policy"]))
    lines += ["", "## On the leaderboard", ""]
    if rows:
        lines += [
            f"Protocol 4's suites that hold {'it' if family is None else 'its held-out maps'}: "
            + ", ".join(f"`{s}`" for s in holding)
            + " (from `benchmarks/results/LEADERBOARD.csv`).",
            "",
            "| suite | policy | episodes | all home | clean | makespan / planner (IQM) |",
            "|---|---|---:|---:|---:|---:|",
        ]
        for r in rows:
            ratio = f"{float(r['makespan_vs_planner_iqm']):.2f}" if r.get("makespan_vs_planner_iqm") else "-"
            lines.append(
                f"| {r['suite']} | {r['policy']} | {r['episodes']} | {float(r['success_rate']):.2f} "
                f"| {float(r['clean_rate']):.2f} | {ratio} |"
            )
    else:
        lines.append("No suite of protocol 4 holds it.")
    lines += [
        "",
        "## Version history",
        "",
        "`-v4` (package 0.7 and later); what changed between versions, and how to migrate: "
        "[the changelog](../changelog.md).",
        "",
    ]
    return "\n".join(lines), _picture(env)


def tutorial_page(script: Path, output: str, seconds: float) -> str:
    """A tutorial's page: its text (the docstring), its code, and what it printed."""
    source = script.read_text()
    doc = re.match(r'\s*"""(.*?)"""\n', source, re.S)
    title, _, body = (doc.group(1).strip() if doc else script.stem).partition("\n")
    code = source[doc.end() :].strip() if doc else source
    return "\n".join(
        [
            f"# {title.strip().rstrip('.')}",
            "",
            body.strip(),
            "",
            f"```python\n{code}\n```",
            "",
            f"What it printed when this site was built ({seconds:.1f} s):",
            "",
            f"```text\n{output.rstrip()}\n```",
            "",
        ]
    )
