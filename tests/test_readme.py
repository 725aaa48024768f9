"""The README's quick-start blocks run as written, each on its own (a reader pastes one)."""

from __future__ import annotations

import re
import runpy
from pathlib import Path

import pytest

README = Path(__file__).resolve().parents[1] / "README.md"


def quick_start_blocks() -> list[str]:
    text = README.read_text()
    section = text[text.index("## Quick start") : text.index("\n## ", text.index("## Quick start") + 5)]
    return re.findall(r"```python\n(.*?)```", section, flags=re.S)


def test_the_quick_start_has_its_two_blocks() -> None:
    blocks = quick_start_blocks()
    assert len(blocks) == 2 and all("import cellular_ants_env" in block for block in blocks)


@pytest.mark.parametrize("index", [0, pytest.param(1, marks=pytest.mark.slow)])
def test_each_quick_start_block_runs_on_its_own(index: int, tmp_path: Path) -> None:
    script = tmp_path / "block.py"
    script.write_text(quick_start_blocks()[index])
    runpy.run_path(str(script), run_name="__main__")  # a fresh namespace: no name from another block


RESULTS = README.parent / "benchmarks" / "results"


def table_rows(text: str) -> list[str]:
    return [line for line in text.splitlines() if line.startswith("| ") and not line.startswith("|---")]


@pytest.mark.parametrize(
    ("results", "prefix"),
    [
        ("heldout.md", ""),
        ("paper_reproduction.md", ""),
        ("physics_acceptance.md", ""),
        ("failure_gallery.md", "benchmarks/results/"),
    ],
)
def test_the_readmes_copies_of_generated_tables_match_their_files(results: str, prefix: str) -> None:
    """The README shows these tables as the benchmark scripts wrote them (pictures linked from the
    README's folder): a figure mended by hand, or a rerun not copied over, fails here."""
    readme = README.read_text()
    rows = table_rows((RESULTS / results).read_text())
    body = [row.replace("](failure_kind_", f"]({prefix}failure_kind_") for row in rows[1:]]  # below the header
    assert body and all(row in readme for row in body), [row for row in body if row not in readme][:3]
