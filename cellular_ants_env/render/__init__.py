"""Rendering: snapshots of the world as RGB arrays or text. Never produces observations."""

from cellular_ants_env.render.frames import CELL_PX, GROUP_COLOURS, render_rgb, render_text

__all__ = ["CELL_PX", "GROUP_COLOURS", "render_rgb", "render_text"]
