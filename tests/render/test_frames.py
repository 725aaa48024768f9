"""Frames: documented shape and colours; text view."""

from __future__ import annotations

import numpy as np

import cellular_ants_env as ca
from cellular_ants_env.render.frames import CELL_PX, FREE, GROUP_COLOURS, MOVING, NEST, OBSTACLE, pheromone_colour
from tests.conftest import act


def pixel(frame: np.ndarray, r: int, c: int, dy: int = 2, dx: int = 2) -> tuple[int, ...]:
    return tuple(int(v) for v in frame[r * CELL_PX + dy, c * CELL_PX + dx])


def test_rgb_frame_shape_and_colours() -> None:
    env = ca.parallel_env("paper_dynamic", render_mode="rgb_array")
    env.reset(seed=0)
    for _ in range(30):
        act(env, **{a: "S" for a in env.agents})
    frame = env.render()
    assert isinstance(frame, np.ndarray) and frame.dtype == np.uint8
    assert frame.shape == (21 * CELL_PX, 25 * CELL_PX, 3)
    assert pixel(frame, 7, 6) == OBSTACLE  # inside the static rectangle
    movers = np.argwhere(env.world.cells(2)[0])
    assert pixel(frame, *movers[0]) == MOVING
    assert pixel(frame, 20, 0) == FREE
    nest = (20, 22)  # slot 4's nest, robot 4 never blocked on its line
    assert pixel(frame, *nest) == GROUP_COLOURS[0]  # robot 4 arrived there
    group1 = env.world.robot_rc[0, 5]
    assert pixel(frame, int(group1[0]), int(group1[1])) == GROUP_COLOURS[1]
    pheromone = env.world.pheromone()[0]
    r, c = np.argwhere((pheromone > 0) & ~env.world.cells(4)[0] & ~env.world.cells(8)[0])[0]
    assert pixel(frame, r, c) == tuple(pheromone_colour(np.array(pheromone[r, c]), 10).tolist())
    free_nest = np.argwhere(env.world.cells(8)[0] & ~env.world.cells(4)[0] & (pheromone == 0))[0]
    assert pixel(frame, *free_nest) == NEST


def test_pheromone_shades_darken_with_level() -> None:
    shades = pheromone_colour(np.arange(11), 10).astype(int).sum(axis=1)
    assert shades[0] == 255 * 3 and all(np.diff(shades[1:]) < 0)


def test_text_view() -> None:
    env = ca.parallel_env("paper_rect", render_mode="ansi")
    env.reset(seed=0)
    act(env, robot_0="S")
    text = env.render()
    assert isinstance(text, str)
    rows = text.splitlines()
    assert len(rows) == 21 and all(len(r) == 25 for r in rows)
    assert rows[0][2] == "9" and rows[1][2] == "a" and rows[0][7] == "b" and rows[6][5] == "#"


def test_render_without_mode_returns_none() -> None:
    env = ca.parallel_env("paper_rect")
    env.reset(seed=0)
    assert env.render() is None


def test_record_video_parallel_works_with_the_env(tmp_path: object) -> None:
    import pytest

    pytest.importorskip("moviepy")
    from pathlib import Path

    from pettingzoo.utils.wrappers import RecordVideoParallel

    folder = Path(str(tmp_path)) / "videos"
    env = RecordVideoParallel(
        ca.parallel_env("paper_rect", render_mode="rgb_array", max_cycles=12),
        str(folder),
        episode_trigger=lambda e: True,
    )
    env.reset(seed=0)
    while env.agents:
        env.step(dict.fromkeys(env.agents, 5))
    env.close()
    videos = list(folder.glob("*.mp4"))
    assert len(videos) == 1 and videos[0].stat().st_size > 0


def test_png_and_gif_files_decode_to_the_frames(tmp_path: object) -> None:
    from pathlib import Path

    from PIL import Image

    from cellular_ants_env.render.png import save_png
    from cellular_ants_env.render.video import save_animation

    env = ca.parallel_env("paper_rect", render_mode="rgb_array")
    env.reset(seed=0)
    first = env.render()
    act(env, robot_0="S")
    second = env.render()
    assert isinstance(first, np.ndarray) and isinstance(second, np.ndarray)
    png = save_png(Path(str(tmp_path)) / "f.png", first)
    assert np.array_equal(np.asarray(Image.open(png).convert("RGB")), first)
    gif = save_animation(Path(str(tmp_path)) / "a.gif", [first, second], fps=5)
    with Image.open(gif) as image:
        assert image.n_frames == 2 and image.size == (first.shape[1], first.shape[0])
