"""The HTML replay: what it stores undoes to the world's frames, the page is self-contained,
and it plays in a real browser without errors (headless Chromium; CI installs it)."""

from __future__ import annotations

import base64
import json
import os
import re
import shutil
import zlib
from pathlib import Path
from typing import Any

import numpy as np
import pytest

import cellular_ants_env as ca
from cellular_ants_env.cli import main
from cellular_ants_env.core.world import MOVER
from cellular_ants_env.evaluation.episode import policy_factory
from cellular_ants_env.evaluation.log import pack
from cellular_ants_env.render.browser import Page, find_chromium
from cellular_ants_env.render.replay import (
    COLLIDED_BIT,
    MOVER_BIT,
    ReplayRecorder,
    replay_cells,
    replay_positions,
)
from cellular_ants_env.rollout import rollout
from tests.conftest import act, ascii_env


def play(scenario: str = "paper_dynamic", policy: str = "ca_rules", seed: int = 0) -> tuple[ReplayRecorder, list[Any]]:
    """An episode recorded, with the world's own frames beside it."""
    env = ca.parallel_env(scenario)
    recorder = ReplayRecorder(env)
    truth: list[Any] = []
    infos: list[Any] = []

    def step(env: Any) -> None:
        recorder.capture(infos[-1])
        world = env.world
        truth.append((world.pheromone()[0].copy(), world.cells(MOVER)[0].copy(), world.robot_rc[0].copy()))

    rollout(env, policy_factory(policy)(env, seed=seed), seed, on_step=step, on_infos=infos.append)
    return recorder, truth


def test_the_stored_frames_undo_to_the_worlds_frames() -> None:
    recorder, truth = play()
    data = recorder.data()
    cells, positions = replay_cells(data), replay_positions(data)
    assert data["frames"] == len(truth) == recorder.frames > 10
    movers_seen = 0
    for t, (pheromone, movers, rc) in enumerate(truth):
        np.testing.assert_array_equal(cells[t] & 0x7F, pheromone)
        np.testing.assert_array_equal((cells[t] & MOVER_BIT) != 0, movers)
        np.testing.assert_array_equal(positions[t], rc)
        movers_seen += int(movers.sum())
    assert movers_seen > 0 and cells.max() & 0x7F > 0  # the moving obstacle and the trails are in it


def unpacked(data: dict[str, Any], key: str, dtype: str = "u1") -> np.ndarray:
    return np.frombuffer(zlib.decompress(base64.b64decode(data[key])), dtype=dtype).reshape(data["frames"], -1)


def test_a_refused_move_is_flagged_on_its_step_only() -> None:
    env = ascii_env("S.\n#.\nN.")
    recorder = ReplayRecorder(env)
    _, infos = env.reset(seed=0)
    recorder.capture(infos)
    *_, infos = act(env, robot_0="S")  # into the obstacle: refused
    recorder.capture(infos)
    *_, infos = act(env, robot_0="E")
    recorder.capture(infos)
    flags = unpacked(recorder.data(), "flags")
    assert [bool(f[0] & COLLIDED_BIT) for f in flags] == [False, True, False]
    headings = unpacked(recorder.data(), "heading")
    assert headings[:, 0].tolist() == [0, 0, 3]  # the last move that moved it: E


def test_the_page_is_self_contained_and_its_text_cannot_close_the_script() -> None:
    env = ca.parallel_env("paper_rect")
    recorder = ReplayRecorder(env, title="</script><script>alert(1)</script>")
    _, infos = env.reset(seed=0)
    recorder.capture(infos)
    page = recorder.html(metrics={"note": "</script><b>x</b>"})
    assert page.count("</script>") == 2  # the data's and the code's own
    assert "<script>alert" not in page and "&lt;/script&gt;" in page
    assert not re.search(r"(src|href)\s*=\s*[\"']?(https?:)?//", page)  # nothing fetched: no network
    data = json.loads(re.search(r'<script id="data" type="application/json">(.*?)</script>', page, re.S).group(1))
    assert data["metrics"] == {"note": "</script><b>x</b>"}


def test_bad_use_is_refused_by_name(tmp_path: Path) -> None:
    env = ca.parallel_env("paper_rect")
    recorder = ReplayRecorder(env)
    with pytest.raises(ValueError, match=r"no frame captured \(call capture\(\)"):
        recorder.data()
    env.reset(seed=0)
    recorder.capture()
    with pytest.raises(ValueError, match="must end in .html"):
        recorder.save(tmp_path / "replay.gif")
    assert not list(tmp_path.iterdir())
    with pytest.raises(TypeError, match="needs an env of this package"):
        ReplayRecorder(object())


def test_the_replay_command_replays_a_logged_episode_from_a_packed_log(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    log = tmp_path / "episodes.jsonl"
    argv = ["evaluate", "--policy", "greedy", "--scenario", "paper_dynamic", "--seed", "3", "--episodes", "1"]
    assert main([*argv, "--out", str(log), "--no-progress"]) == 0
    pack(log)
    log.unlink()
    out = tmp_path / "r.html"
    assert main(["replay", str(log), "--index", "0", "--out", str(out)]) == 0
    printed = capsys.readouterr().out
    assert "paper_dynamic with greedy, seed 3" in printed and "the replayed episode has the logged metrics" in printed
    assert out.read_text().startswith("<!DOCTYPE html>")
    with pytest.raises(SystemExit):
        main(["replay", str(log), "--index", "1", "--out", str(out)])
    assert "--index must be in 0..0" in capsys.readouterr().err
    with pytest.raises(SystemExit):
        main(["replay", "--out", str(tmp_path / "r.png")])
    assert "a replay is an .html file" in capsys.readouterr().err


def chromium() -> str:
    found = find_chromium()
    if found is None:
        if os.environ.get("CELLULAR_ANTS_REQUIRE_BROWSER"):
            pytest.fail("CELLULAR_ANTS_REQUIRE_BROWSER is set and no Chromium is on PATH")
        pytest.skip("no headless Chromium (apt-get install chromium)")
    return found


def keep(shot: Path) -> None:
    """Copy a screenshot to $CELLULAR_ANTS_SCREENSHOTS, when set, to look at."""
    folder = os.environ.get("CELLULAR_ANTS_SCREENSHOTS")
    if folder:
        Path(folder).mkdir(parents=True, exist_ok=True)
        shutil.copy(shot, Path(folder) / shot.name)


def test_the_replay_plays_pauses_and_scrubs_in_a_browser(tmp_path: Path) -> None:
    recorder, truth = play("paper_dynamic", "ca_rules")
    page_file = recorder.save(tmp_path / "replay.html")
    with Page(chromium=chromium()) as page:
        page.open(page_file)
        page.wait_for("document.body.dataset.ready === '1'")
        assert page.evaluate("replay.frames") == len(truth)
        assert page.evaluate("document.getElementById('step').textContent") == f"step 0 / {len(truth) - 1}"
        page.evaluate("document.getElementById('play').click()")
        page.wait_for("replay.frame() >= 5", timeout=20)  # it plays
        page.evaluate("document.getElementById('play').click()")
        paused = page.evaluate("replay.frame()")
        page.evaluate("new Promise(r => setTimeout(r, 300))")
        assert page.evaluate("replay.frame()") == paused  # and pauses
        page.evaluate("const s = document.getElementById('scrub'); s.value = '30'; s.dispatchEvent(new Event('input'))")
        assert page.evaluate("replay.frame()") == 30  # and scrubs
        page.evaluate("document.dispatchEvent(new KeyboardEvent('keydown', {key: 'ArrowRight'}))")
        assert page.evaluate("replay.frame()") == 31
        home = int((np.array([(f[2] >= 0).all() for f in truth])).sum())  # frames exist for every step
        assert home == len(truth)
        text = page.evaluate("document.getElementById('live').textContent")
        assert text.startswith("robots home")
        # a pixel of the moving obstacle where the world has it at step 31
        movers = np.argwhere(truth[31][1])
        assert len(movers)
        r, c = movers[0]
        colour = page.evaluate(
            "(() => { const v = document.getElementById('view'), px = v.width / "
            f"{recorder.width}; const d = v.getContext('2d').getImageData(({c} + 0.5) * px, ({r} + 0.5) * px, 1, 1)"
            ".data; return [d[0], d[1], d[2]]; })()"
        )
        assert colour == [140, 90, 40]
        shot = page.screenshot(tmp_path / "replay_paper_dynamic.png")
        assert not page.errors, page.errors
    assert shot.stat().st_size > 10_000
    keep(shot)


def test_a_broken_replay_says_so_in_the_page_and_the_console(tmp_path: Path) -> None:
    env = ca.parallel_env("paper_rect")
    recorder = ReplayRecorder(env)
    env.reset(seed=0)
    recorder.capture()
    text = recorder.html()
    good = recorder.data()["cells"]
    broken = tmp_path / "broken.html"
    broken.write_text(text.replace(good, base64.b64encode(b"not deflate").decode()))
    with Page(chromium=chromium()) as page:
        page.open(broken)
        page.wait_for("document.getElementById('status').textContent !== ''", timeout=20)
        assert "cannot play this replay" in page.evaluate("document.getElementById('status').textContent")
        assert page.errors  # the test above would see this


def test_a_closed_page_leaves_no_chromium_process_or_profile() -> None:
    with Page(chromium=chromium()) as page:
        page.open("about:blank")
        group, profile = page._process.pid, page._profile.name
        assert Path(profile).is_dir()
    assert not Path(profile).exists()
    assert live_in_group(group) == []  # helpers gone too (a zombie left to init is not alive)


def live_in_group(group: int) -> list[int]:
    """Processes of process group ``group`` that are not zombies (from /proc)."""
    found = []
    for stat in Path("/proc").glob("[0-9]*/stat"):
        try:
            fields = stat.read_text().rsplit(")", 1)[1].split()
        except OSError:
            continue
        if int(fields[2]) == group and fields[0] != "Z":
            found.append(int(stat.parent.name))
    return found
