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
