"""Write an RGB frame as a PNG file with the standard library only (zlib)."""

from __future__ import annotations

import struct
import zlib
from pathlib import Path

import numpy as np
import numpy.typing as npt

from cellular_ants_env.files import write_bytes


def png_bytes(frame: npt.NDArray[np.uint8]) -> bytes:
    """Encode an ``(H, W, 3)`` uint8 frame as PNG (8-bit RGB, no filtering)."""
    if frame.ndim != 3 or frame.shape[2] != 3 or frame.dtype != np.uint8:
        raise ValueError(f"frame must be an (H, W, 3) uint8 array, got shape {frame.shape} and dtype {frame.dtype}")
    height, width, _ = frame.shape
    raw = np.concatenate([np.zeros((height, 1), dtype=np.uint8), frame.reshape(height, -1)], axis=1)

    def chunk(kind: bytes, data: bytes) -> bytes:
        return struct.pack(">I", len(data)) + kind + data + struct.pack(">I", zlib.crc32(kind + data) & 0xFFFFFFFF)

    header = struct.pack(">IIBBBBB", width, height, 8, 2, 0, 0, 0)
    return (
        b"\x89PNG\r\n\x1a\n"
        + chunk(b"IHDR", header)
        + chunk(b"IDAT", zlib.compress(raw.tobytes(), 9))
        + chunk(b"IEND", b"")
    )


def save_png(path: str | Path, frame: npt.NDArray[np.uint8]) -> Path:
    """Write ``frame`` to ``path`` atomically (through a temporary file in the same folder)."""
    return write_bytes(path, png_bytes(frame))
