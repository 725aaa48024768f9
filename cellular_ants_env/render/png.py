"""Write an RGB frame as a PNG file (encoded by Pillow, written atomically)."""

from __future__ import annotations

import io
from pathlib import Path

import numpy as np
import numpy.typing as npt
from PIL import Image

from cellular_ants_env.files import write_bytes


def png_bytes(frame: npt.NDArray[np.uint8]) -> bytes:
    """Encode an ``(H, W, 3)`` uint8 frame as PNG (8-bit RGB)."""
    if frame.ndim != 3 or frame.shape[2] != 3 or frame.dtype != np.uint8:
        raise ValueError(f"frame must be an (H, W, 3) uint8 array, got shape {frame.shape} and dtype {frame.dtype}")
    buffer = io.BytesIO()
    Image.fromarray(frame).save(buffer, format="PNG", optimize=True)
    return buffer.getvalue()


def save_png(path: str | Path, frame: npt.NDArray[np.uint8]) -> Path:
    """Write ``frame`` to ``path`` atomically (through a temporary file in the same folder)."""
    return write_bytes(path, png_bytes(frame))
