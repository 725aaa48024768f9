"""Animated GIF (Pillow) and MP4 (imageio with its ffmpeg plugin) export of frame sequences."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import numpy as np
import numpy.typing as npt

from cellular_ants_env.files import atomic_path

FORMATS = (".gif", ".mp4")
#: What an MP4 needs, said when it is missing.
MP4_NEEDS = "MP4 export needs imageio and its ffmpeg plugin: pip install 'cellular-ants-env[video]'"


def save_animation(path: str | Path, frames: Sequence[npt.NDArray[np.uint8]], fps: int = 5) -> Path:
    """Write ``frames`` (``(H, W, 3)`` uint8) to ``path`` (``.gif`` or ``.mp4``), atomically."""
    path = Path(path)
    suffix = path.suffix.lower()
    if suffix not in FORMATS:
        raise ValueError(f"animation path {str(path)!r} must end in one of {', '.join(FORMATS)}")
    if not frames:
        raise ValueError("no frames to write")
    if fps < 1:
        raise ValueError(f"fps must be >= 1, got {fps}")
    with atomic_path(path) as tmp:
        if suffix == ".gif":
            _write_gif(tmp, frames, fps)
        else:
            _write_mp4(tmp, frames, fps)
    return path


def check_writer(path: str | Path) -> None:
    """``ImportError`` naming the extra to install when the writer of ``path``'s format is
    missing (checked before any episode is played)."""
    if Path(path).suffix.lower() == ".mp4":
        import importlib.util

        if importlib.util.find_spec("imageio") is None or importlib.util.find_spec("imageio_ffmpeg") is None:
            raise ImportError(MP4_NEEDS)


def _write_gif(path: str, frames: Sequence[npt.NDArray[np.uint8]], fps: int) -> None:
    try:
        from PIL import Image
    except ImportError:
        raise ImportError("GIF export needs Pillow: pip install pillow") from None
    images = [Image.fromarray(np.asarray(f, dtype=np.uint8)) for f in frames]
    images[0].save(path, save_all=True, append_images=images[1:], duration=int(1000 / fps), loop=0, optimize=False)


def _write_mp4(path: str, frames: Sequence[npt.NDArray[np.uint8]], fps: int) -> None:
    try:
        import imageio.v3 as iio
    except ImportError:
        raise ImportError(MP4_NEEDS) from None
    iio.imwrite(path, np.stack(frames), fps=fps, codec="libx264", macro_block_size=1)
