"""Sampled mutation testing of the compiled grid step (``backends/grid/kernel.py``).

mutmut does not mutate decorated functions, and every stage of the kernel is decorated, so this
script mutates it itself: it lists every place in the kernel's function bodies where one token
can be swapped for another (a comparison for its neighbour, ``and`` for ``or``, ``+`` for
``-``, a literal 0 or 1 for the other, ``True`` for ``False``), draws ``--sample`` of them with a
fixed seed, and for each one writes the mutated kernel into a copy of the package and runs the
kernel's tests there with ``NUMBA_DISABLE_JIT=1`` (the stages run as plain Python, no compile).
A mutant is killed when a test fails or the run exceeds ``--timeout`` seconds. Writes
``benchmarks/results/kernel_mutation.json`` and prints the score and the survivors.

    python benchmarks/kernel_mutation.py [--sample 60] [--seed 0]
"""

from __future__ import annotations

import argparse
import io
import json
import os
import random
import shutil
import subprocess
import sys
import tempfile
import tokenize
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parent.parent
KERNEL = Path("cellular_ants_env/backends/grid/kernel.py")
TESTS = ("tests/core/test_stages.py", "tests/core/test_step_paths_agree.py", "tests/env/test_golden.py")
SWAPS = {
    "<": "<=", "<=": "<", ">": ">=", ">=": ">", "==": "!=", "!=": "==", "and": "or", "or": "and",
    "+": "-", "-": "+", "+=": "-=", "0": "1", "1": "0", "True": "False", "False": "True",
}  # fmt: skip


def mutation_sites(source: str) -> list[tuple[int, int, str, str]]:
    """``(line, column, token, replacement)`` of every swappable token inside a function body."""
    lines = source.splitlines()
    inside = [False] * (len(lines) + 2)
    depth_def = None
    for number, text in enumerate(lines, start=1):
        stripped = text.lstrip()
        indent = len(text) - len(stripped)
        if stripped.startswith("def "):
            depth_def = indent
        elif depth_def is not None and stripped and indent <= depth_def and not stripped.startswith((")", "#")):
            depth_def = None
        inside[number] = depth_def is not None and not stripped.startswith(("def ", '"""', "#"))
    sites = []
    for tok in tokenize.generate_tokens(io.StringIO(source).readline):
        if tok.type in (tokenize.OP, tokenize.NAME, tokenize.NUMBER) and tok.string in SWAPS:
            row, col = tok.start
            if inside[row] and '"""' not in lines[row - 1]:
                sites.append((row, col, tok.string, SWAPS[tok.string]))
    return sites


def mutate(source: str, site: tuple[int, int, str, str]) -> str:
    line, col, old, new = site
    lines = source.splitlines(keepends=True)
    text = lines[line - 1]
    lines[line - 1] = text[:col] + new + text[col + len(old) :]
    return "".join(lines)


def run_tests(tree: Path, timeout: float) -> bool:
    """Whether the kernel's tests pass in the copy ``tree``."""
    env = {**os.environ, "NUMBA_DISABLE_JIT": "1", "PYTHONPATH": str(tree)}
    try:
        done = subprocess.run(
            [sys.executable, "-m", "pytest", "-q", "-x", "-p", "no:cacheprovider", *TESTS],
            cwd=tree, env=env, capture_output=True, timeout=timeout,
        )  # fmt: skip
    except subprocess.TimeoutExpired:
        return False
    return done.returncode == 0


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--sample", type=int, default=60, help="mutants drawn (default 60)")
    parser.add_argument("--seed", type=int, default=0, help="seed of the draw (default 0)")
    parser.add_argument("--timeout", type=float, default=300.0, help="seconds per mutant before it counts as killed")
    parser.add_argument("--out", type=Path, default=ROOT / "benchmarks" / "results" / "kernel_mutation.json")
    args = parser.parse_args()
    source = (ROOT / KERNEL).read_text()
    sites = mutation_sites(source)
    drawn = sorted(random.Random(args.seed).sample(sites, min(args.sample, len(sites))))
    results: list[dict[str, Any]] = []
    with tempfile.TemporaryDirectory() as tmp:
        tree = Path(tmp) / "tree"
        shutil.copytree(ROOT, tree, ignore=shutil.ignore_patterns(".git", "mutants", "results", "__pycache__"))
        if not run_tests(tree, args.timeout):
            raise SystemExit("the kernel's tests fail without a mutation")
        for k, site in enumerate(drawn):
            (tree / KERNEL).write_text(mutate(source, site))
            killed = not run_tests(tree, args.timeout)
            line = source.splitlines()[site[0] - 1].strip()
            results.append({"line": site[0], "from": site[2], "to": site[3], "code": line, "killed": killed})
            print(f"{k + 1}/{len(drawn)} line {site[0]}: {site[2]} -> {site[3]}: {'killed' if killed else 'SURVIVED'}")
        (tree / KERNEL).write_text(source)
    n_killed = sum(bool(r["killed"]) for r in results)
    summary = {"sites": len(sites), "sampled": len(results), "killed": n_killed, "seed": args.seed, "mutants": results}
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(json.dumps(summary, indent=1) + "\n")
    print(f"\n{n_killed} of {len(results)} sampled mutants killed ({100 * n_killed / max(len(results), 1):.1f}%), "
          f"{len(sites)} sites in all; survivors:")  # fmt: skip
    for r in results:
        if not r["killed"]:
            print(f"  line {r['line']}: {r['from']} -> {r['to']}: {r['code']}")


if __name__ == "__main__":
    main()
