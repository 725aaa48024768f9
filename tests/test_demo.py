"""The demo entry point runs the paper's scenario and writes its metrics."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

from cellular_ants_env.__main__ import main


def test_demo_prints_metrics_and_writes_json(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "res" / "demo.json"
    assert main(["--json", str(out)]) == 0
    printed = capsys.readouterr().out
    assert "scenario paper_rect" in printed and "success_rate" in printed
    record = json.loads(out.read_text())
    assert record["scenario"] == "paper_rect" and 0.0 <= record["metrics"]["success_rate"] <= 1.0
    assert not list(out.parent.glob(".*tmp"))  # no temporary file left behind


def test_demo_rejects_unknown_scenario() -> None:
    proc = subprocess.run(
        [sys.executable, "-m", "cellular_ants_env", "--scenario", "nope"], capture_output=True, text=True
    )
    assert proc.returncode == 2 and "unknown scenario 'nope'; allowed: paper_rect" in proc.stderr
