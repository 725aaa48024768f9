"""A replay of an episode as one self-contained HTML file: play, pause, scrub.

``ReplayRecorder`` keeps, after the reset and after every step, what the world shows (robots'
cells, status, slots, headings and refused moves; pheromone levels and moving obstacles) and
writes a page with everything inline: the data (compressed with zlib, base64), the script and
the style. No server, no network: the browser inflates the data with its own
``DecompressionStream``. Usage with a live env (either backend)::

    recorder = ReplayRecorder(env)
    observations, infos = env.reset(seed=0)
    recorder.capture(infos)
    while env.agents:
        observations, rewards, terminations, truncations, infos = env.step(actions)
        recorder.capture(infos)
    recorder.save("replay.html")

Frames are stored as differences from the frame before (pheromone and movers XORed, robot
cells as steps), which deflate to a few bytes a robot a step: a 1,000-robot, 500-step episode
on a 256 x 256 map is a file of a few MB. Pheromone levels above 127 are shown as 127.
"""

from __future__ import annotations

import base64
import html
import json
import zlib
from collections.abc import Mapping
from pathlib import Path
from typing import Any, Final

import numpy as np
import numpy.typing as npt

from cellular_ants_env.core.world import MOVER, WALL, World
from cellular_ants_env.core.world import NEST as NEST_BIT
from cellular_ants_env.files import write_text
from cellular_ants_env.render.frames import GROUP_COLOURS, MOVING, NEST, OBSTACLE, pheromone_colour
from cellular_ants_env.types import MOVES

#: Cell codes of the static layer.
STATIC_FREE, STATIC_WALL, STATIC_NEST = 0, 1, 2
#: Bit of the dynamic layer marking a moving obstacle (the low 7 bits: pheromone level).
MOVER_BIT: Final = 0x80
#: Bit of a robot's flags marking a refused move on that step (the low 2 bits: its status).
COLLIDED_BIT: Final = 0x4


def _pack(array: npt.NDArray[Any]) -> str:
    """``array``'s bytes (little endian, C order) deflated and base64-encoded."""
    data = np.ascontiguousarray(array)
    if data.dtype.byteorder == ">":
        data = data.byteswap().view(data.dtype.newbyteorder("<"))
    return base64.b64encode(zlib.compress(data.tobytes(), 9)).decode("ascii")


def _world(env: Any) -> World:
    world = getattr(env, "world", env)
    if not isinstance(world, World):
        raise TypeError(
            f"ReplayRecorder needs an env of this package (with .world) or a World, got {type(env).__name__}"
        )
    return world


class ReplayRecorder:
    """Frames of environment 0 of an env's world, written out as an HTML replay."""

    def __init__(self, env: Any, title: str | None = None) -> None:
        self._env = env
        world = _world(env)
        scenario = getattr(env, "scenario", None)
        self.title = title if title is not None else str(getattr(scenario, "name", "episode"))
        self.agents: list[str] = list(getattr(env, "possible_agents", [f"robot_{i}" for i in range(world.n_robots)]))
        if len(self.agents) != world.n_robots:
            raise ValueError(f"ReplayRecorder: {len(self.agents)} agent names for {world.n_robots} robots")
        self.height, self.width, self.levels = world.height, world.width, world.levels
        self.group_size = world.group_size
        static = np.zeros((self.height, self.width), dtype=np.uint8)
        static[world.cells(NEST_BIT)[0]] = STATIC_NEST
        static[world.cells(WALL)[0]] = STATIC_WALL
        self._static = static
        self._group = world.group[0].astype(np.uint8)
        self._cells: list[npt.NDArray[np.uint8]] = []
        self._rc: list[npt.NDArray[np.int16]] = []
        self._flags: list[npt.NDArray[np.uint8]] = []
        self._heading: list[npt.NDArray[np.uint8]] = []
        self._slot: list[npt.NDArray[np.uint16]] = []

    @property
    def frames(self) -> int:
        """Frames captured so far."""
        return len(self._cells)

    def capture(self, infos: Mapping[str, Mapping[str, Any]] | None = None) -> None:
        """Keep the world as it is now; ``infos`` (the reset's or the step's) mark the robots
        whose move was refused (``info["collided"]``)."""
        world = _world(self._env)
        level = np.minimum(world.pheromone()[0], 127).astype(np.uint8)
        level[world.cells(MOVER)[0]] |= MOVER_BIT
        self._cells.append(level)
        self._rc.append(world.robot_rc[0].astype(np.int16))
        flags = world.status[0].astype(np.uint8)
        if infos:
            hit = np.array([bool(infos.get(a, {}).get("collided", False)) for a in self.agents])
            flags[hit] |= COLLIDED_BIT
        self._flags.append(flags)
        self._heading.append(world.heading[0].astype(np.uint8))
        self._slot.append(world.slot[0].astype(np.uint16))

    def data(self, metrics: Mapping[str, Any] | None = None) -> dict[str, Any]:
        """The page's data: sizes and colours as JSON values, the frames packed."""
        if not self._cells:
            raise ValueError("ReplayRecorder: no frame captured (call capture() after reset and after each step)")
        cells = np.stack(self._cells)
        cells[1:] ^= cells[:-1].copy()
        rc = np.stack(self._rc)
        rc[1:] -= rc[:-1].copy()  # int16 steps; the page adds them up again
        flags, heading = np.stack(self._flags), np.stack(self._heading)
        slot = np.stack(self._slot)
        if metrics is None and hasattr(self._env, "episode_metrics") and not getattr(self._env, "agents", True):
            metrics = self._env.episode_metrics()
        return {
            "title": self.title,
            "height": self.height,
            "width": self.width,
            "robots": len(self.agents),
            "frames": len(self._cells),
            "levels": min(self.levels, 127),
            "group_size": self.group_size,
            "agents": self.agents,
            "moves": MOVES.tolist(),
            "colours": {
                "groups": [list(c) for c in GROUP_COLOURS],
                "wall": list(OBSTACLE),
                "mover": list(MOVING),
                "nest": list(NEST),
                # the frames' own colour of each stored level (0 is free: white)
                "pheromone": pheromone_colour(np.arange(min(self.levels, 127) + 1), self.levels).tolist(),
            },
            "metrics": {str(k): _plain(v) for k, v in (metrics or {}).items()},
            "static": _pack(self._static),
            "group": _pack(self._group),
            "cells": _pack(cells),
            "rc": _pack(rc),
            "flags": _pack(flags),
            "heading": _pack(heading),
            "slot": _pack(slot),
        }

    def html(self, metrics: Mapping[str, Any] | None = None) -> str:
        """The self-contained page."""
        payload = json.dumps(self.data(metrics), separators=(",", ":"))
        # no "<" at all in the JSON: nothing in it can close the script element or open a comment
        payload = payload.replace("<", "\\u003c")
        return (
            _PAGE.replace("__TITLE__", html.escape(self.title))
            .replace("__STYLE__", _STYLE)
            .replace("__SCRIPT__", _SCRIPT)
            .replace("__DATA__", payload)
        )

    def save(self, path: str | Path, metrics: Mapping[str, Any] | None = None) -> Path:
        """Write the page to ``path`` (atomically); returns the path."""
        path = Path(path)
        if path.suffix.lower() not in (".html", ".htm"):
            raise ValueError(f"replay file {str(path)!r}: the name must end in .html")
        write_text(path, self.html(metrics))
        return path


def _plain(value: Any) -> Any:
    """A metric as a JSON value (numpy scalars to Python's)."""
    if isinstance(value, np.generic):
        return value.item()
    if isinstance(value, (list, tuple)):
        return [_plain(v) for v in value]
    return value if isinstance(value, (int, float, str, bool)) or value is None else str(value)


def replay_cells(data: Mapping[str, Any]) -> npt.NDArray[np.uint8]:
    """``(frames, H, W)`` dynamic layer of a page's data, undone as the page undoes it (tests)."""
    raw = np.frombuffer(zlib.decompress(base64.b64decode(data["cells"])), dtype=np.uint8)
    frames = raw.reshape(int(data["frames"]), int(data["height"]), int(data["width"])).copy()
    for t in range(1, len(frames)):
        frames[t] ^= frames[t - 1]
    return frames


def replay_positions(data: Mapping[str, Any]) -> npt.NDArray[np.int16]:
    """``(frames, N, 2)`` robot cells of a page's data (tests)."""
    raw = np.frombuffer(zlib.decompress(base64.b64decode(data["rc"])), dtype="<i2")
    return np.cumsum(raw.reshape(int(data["frames"]), int(data["robots"]), 2), axis=0, dtype=np.int16)


_PAGE: Final = """<!DOCTYPE html>
<html lang="en"><head><meta charset="utf-8">
<meta name="viewport" content="width=device-width, initial-scale=1">
<title>__TITLE__: cellular ants replay</title>
<style>__STYLE__</style></head>
<body>
<header><h1>__TITLE__</h1><span id="status"></span></header>
<div id="controls">
<button id="play" title="play / pause (space)">&#9654; play</button>
<button id="back" title="one step back (left arrow)">&#9664;</button>
<button id="next" title="one step on (right arrow)">&#9654;&#9654;</button>
<input id="scrub" type="range" min="0" max="0" value="0" aria-label="step">
<label>speed <select id="speed"><option>5</option><option>10</option><option selected>30</option>
<option>60</option><option>120</option></select> steps/s</label>
<label><input id="ids" type="checkbox" checked> slots</label>
<span id="step"></span>
</div>
<main><canvas id="view"></canvas><aside><table id="live"></table><p id="robot">point at a robot for its id</p>
<h2>episode</h2><table id="metrics"></table>
<p class="legend"><span class="sw wall"></span>obstacle <span class="sw mover"></span>moving obstacle
<span class="sw nest"></span>nest <span class="sw pher"></span>pheromone <span class="sw hit"></span>refused move
&#9675; arrived (black ring)</p></aside></main>
<script id="data" type="application/json">__DATA__</script>
<script>__SCRIPT__</script>
</body></html>
"""

_STYLE: Final = """
body{font:14px system-ui,sans-serif;margin:0;background:#f6f6f4;color:#222}
header{display:flex;gap:1em;align-items:baseline;padding:.5em 1em}h1{font-size:1.2em;margin:0}
#controls{display:flex;gap:.6em;align-items:center;padding:0 1em .5em;flex-wrap:wrap}
#scrub{flex:1;min-width:200px}main{display:flex;gap:1em;padding:0 1em 1em;align-items:flex-start}
canvas{background:#fff;border:1px solid #bbb;image-rendering:pixelated;max-width:75vw;max-height:85vh}
aside{min-width:220px}table{border-collapse:collapse}td{padding:1px 6px}td+td{text-align:right}
h2{font-size:1em;margin:1em 0 .2em}.legend{line-height:1.8}.sw{display:inline-block;width:.9em;height:.9em;
vertical-align:middle;border:1px solid #999;margin-left:.4em}.wall{background:rgb(34,85,51)}
.mover{background:rgb(140,90,40)}.nest{background:rgb(205,225,205)}.pher{background:rgb(20,70,200)}
.hit{background:#fff;border:2px solid #e00;border-radius:50%}#status{color:#a00}
"""

_SCRIPT: Final = r"""
"use strict";
const D = JSON.parse(document.getElementById("data").textContent);
const H = D.height, W = D.width, N = D.robots, T = D.frames;
async function inflate(b64) {
  const bin = atob(b64), bytes = new Uint8Array(bin.length);
  for (let i = 0; i < bin.length; i++) bytes[i] = bin.charCodeAt(i);
  const stream = new Blob([bytes]).stream().pipeThrough(new DecompressionStream("deflate"));
  return new Uint8Array(await new Response(stream).arrayBuffer());
}
function rgb(c) { return "rgb(" + c[0] + "," + c[1] + "," + c[2] + ")"; }
async function main() {
  const statik = await inflate(D.static), group = await inflate(D.group);
  const cells = await inflate(D.cells), flags = await inflate(D.flags), heading = await inflate(D.heading);
  const rc = new Int16Array((await inflate(D.rc)).buffer), slot = new Uint16Array((await inflate(D.slot)).buffer);
  const HW = H * W;
  for (let t = 1; t < T; t++) {  // undo the differences: XOR for cells, sums for positions
    const a = t * HW, b = a - HW;
    for (let k = 0; k < HW; k++) cells[a + k] ^= cells[b + k];
    const p = t * N * 2, q = p - N * 2;
    for (let k = 0; k < N * 2; k++) rc[p + k] += rc[q + k];
  }
  const home = new Int32Array(T), hits = new Int32Array(T);
  let total = 0;
  for (let t = 0; t < T; t++) {
    let h = 0, c = 0;
    for (let i = 0; i < N; i++) { const f = flags[t * N + i]; if ((f & 3) === 2) h++; if (f & 4) c++; }
    total += c; home[t] = h; hits[t] = total;
  }
  const px = Math.max(2, Math.min(24, Math.floor(900 / Math.max(H, W))));
  const canvas = document.getElementById("view");
  canvas.width = W * px; canvas.height = H * px;
  const ctx = canvas.getContext("2d");
  const base = document.createElement("canvas"); base.width = W; base.height = H;
  const bctx = base.getContext("2d"), image = bctx.createImageData(W, H);
  const C = D.colours, lut = C.pheromone;  // lut[level]: the colour render_rgb gives that level
  const groupColour = C.groups.map(rgb);
  const scrub = document.getElementById("scrub"), stepLabel = document.getElementById("step");
  const live = document.getElementById("live"), ids = document.getElementById("ids");
  scrub.max = String(T - 1);
  const metrics = document.getElementById("metrics");
  for (const [k, v] of Object.entries(D.metrics)) {
    const row = metrics.insertRow(); row.insertCell().textContent = k;
    row.insertCell().textContent = typeof v === "number" && !Number.isInteger(v) ? v.toFixed(3) : String(v);
  }
  let frame = 0, playing = false, last = 0;
  function draw(t) {
    const px0 = image.data, off = t * HW;
    for (let k = 0; k < HW; k++) {
      const s = statik[k], v = cells[off + k];
      const c = s === 1 ? C.wall : (v & 128) ? C.mover : (v & 127) ? lut[v & 127] : s === 2 ? C.nest : lut[0];
      px0[4 * k] = c[0]; px0[4 * k + 1] = c[1]; px0[4 * k + 2] = c[2]; px0[4 * k + 3] = 255;
    }
    bctx.putImageData(image, 0, 0);
    ctx.imageSmoothingEnabled = false;
    ctx.drawImage(base, 0, 0, W * px, H * px);
    const r = px * 0.42, showIds = ids.checked && px >= 12;
    ctx.lineWidth = Math.max(1, px / 8);
    ctx.font = Math.floor(px * 0.5) + "px sans-serif"; ctx.textAlign = "center"; ctx.textBaseline = "middle";
    for (let i = 0; i < N; i++) {
      const f = flags[t * N + i];
      if ((f & 3) === 0) continue;  // waiting: not on the map yet
      const y = (rc[(t * N + i) * 2] + 0.5) * px, x = (rc[(t * N + i) * 2 + 1] + 0.5) * px;
      ctx.fillStyle = groupColour[group[i] % groupColour.length];
      ctx.beginPath(); ctx.arc(x, y, r, 0, 2 * Math.PI); ctx.fill();
      if ((f & 3) === 2) { ctx.strokeStyle = "#000"; ctx.stroke(); }
      if (f & 4) { ctx.strokeStyle = "#e00"; ctx.lineWidth = Math.max(2, px / 5);
        ctx.beginPath(); ctx.arc(x, y, r * 1.25, 0, 2 * Math.PI); ctx.stroke(); ctx.lineWidth = Math.max(1, px / 8); }
      const m = D.moves[heading[t * N + i]];
      if (px >= 6 && (m[0] || m[1])) {
        const u = m[1] / Math.hypot(m[0], m[1]), v = m[0] / Math.hypot(m[0], m[1]);
        ctx.strokeStyle = "#fff"; ctx.beginPath(); ctx.moveTo(x + u * r * 0.55, y + v * r * 0.55);
        ctx.lineTo(x + u * r, y + v * r); ctx.stroke();
      }
      if (showIds) { ctx.fillStyle = "#fff"; ctx.fillText(String(slot[t * N + i]), x, y); }
    }
    stepLabel.textContent = "step " + t + " / " + (T - 1);
    live.innerHTML = "";
    for (const [k, v] of [["robots home", home[t] + " / " + N], ["refused moves so far", hits[t]]]) {
      const row = live.insertRow(); row.insertCell().textContent = k; row.insertCell().textContent = String(v);
    }
    scrub.value = String(t);
  }
  function show(t) { frame = Math.max(0, Math.min(T - 1, t)); draw(frame); }
  const play = document.getElementById("play");
  function setPlaying(on) { playing = on; play.innerHTML = on ? "&#10073;&#10073; pause" : "&#9654; play";
    if (on && frame >= T - 1) show(0); last = performance.now(); }
  function tick(now) {
    if (playing) {
      const every = 1000 / Number(document.getElementById("speed").value);
      if (now - last >= every) { last = now; if (frame >= T - 1) setPlaying(false); else show(frame + 1); }
    }
    requestAnimationFrame(tick);
  }
  play.onclick = () => setPlaying(!playing);
  document.getElementById("back").onclick = () => { setPlaying(false); show(frame - 1); };
  document.getElementById("next").onclick = () => { setPlaying(false); show(frame + 1); };
  scrub.oninput = () => { setPlaying(false); show(Number(scrub.value)); };
  ids.onchange = () => draw(frame);
  document.addEventListener("keydown", e => {
    if (e.key === " ") { e.preventDefault(); setPlaying(!playing); }
    else if (e.key === "ArrowLeft") { setPlaying(false); show(frame - 1); }
    else if (e.key === "ArrowRight") { setPlaying(false); show(frame + 1); }
  });
  const robotLine = document.getElementById("robot");
  const status = ["waiting", "on its way", "home"];
  canvas.onmousemove = e => {
    const box = canvas.getBoundingClientRect();
    const col = Math.floor((e.clientX - box.left) / box.width * W);
    const row = Math.floor((e.clientY - box.top) / box.height * H);
    for (let i = 0; i < N; i++) {
      const k = frame * N + i;
      if ((flags[k] & 3) !== 0 && rc[2 * k] === row && rc[2 * k + 1] === col) {
        robotLine.textContent = D.agents[i] + ": group " + group[i] + ", slot " + slot[k] + ", " + status[flags[k] & 3]
          + (flags[k] & 4 ? ", move refused" : "");
        return;
      }
    }
    robotLine.textContent = "cell (" + row + ", " + col + ")";
  };
  window.replay = { frames: T, show: show, frame: () => frame, draw: draw };
  const start = /step=(\d+)/.exec(location.hash);
  show(start ? Number(start[1]) : 0);
  requestAnimationFrame(tick);
  document.body.dataset.ready = "1";
}
main().catch(err => { document.getElementById("status").textContent = "cannot play this replay: " + err; throw err; });
"""
