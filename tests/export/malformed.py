"""Malformed EXR files, made from valid ones written by ``write_exr``."""
import struct
from pathlib import Path

import numpy as np
import OpenEXR

from pipeline.export.exr import write_exr


def huge_window(path: Path, side: int = 200_000) -> Path:
    """A small valid file whose header claims a ``side`` x ``side`` data window."""
    write_exr(str(path), {"color": np.ones((4, 5, 3), np.float32)}, {})
    data = bytearray(path.read_bytes())
    key = b"dataWindow\x00box2i\x00"
    at = data.index(key) + len(key) + 4  # after the attribute's size field
    data[at:at + 16] = struct.pack("<4i", 0, 0, side - 1, side - 1)
    path.write_bytes(bytes(data))
    return path


def truncated(path: Path, buffers: dict[str, np.ndarray]) -> Path:
    """``buffers`` written, then cut in half."""
    write_exr(str(path), buffers, {})
    path.write_bytes(path.read_bytes()[: path.stat().st_size // 2])
    return path


def many_channels(path: Path, count: int) -> Path:
    """``count`` one-pixel-row channels named like layers."""
    channels = {f"color{i}.R": np.zeros((2, 2), np.float32) for i in range(count)}
    with OpenEXR.File({"type": OpenEXR.scanlineimage}, channels) as f:
        f.write(str(path))
    return path
