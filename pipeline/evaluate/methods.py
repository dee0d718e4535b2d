"""Methods under evaluation and their timing.

A method maps full buffers at one total spp (``Item.buffers(spp)``: name -> (H, W, C) float32,
linear HDR) to an (H, W, 3) linear HDR image. Methods must not modify the buffers.
"""
from __future__ import annotations

import statistics
import time
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

Buffers = dict[str, np.ndarray]


@dataclass(frozen=True)
class Method:
    """``fn(buffers) -> (H, W, 3)``. ``timed=False`` marks a free baseline: it is run once and
    reported at 0 seconds per megapixel."""

    name: str
    fn: Callable[[Buffers], np.ndarray]
    timed: bool = True


def _noisy(buffers: Buffers) -> np.ndarray:
    return buffers["color"]


#: The undenoised Monte Carlo estimate.
NOISY = Method("noisy", _noisy, timed=False)


def time_method(method: Method, buffers: Buffers, repeats: int) -> tuple[np.ndarray, float]:
    """Run ``method`` once to warm up, then ``repeats`` timed runs. Returns the last output and the
    median wall time in seconds per megapixel (0.0 for an untimed method)."""
    if repeats < 1:
        raise ValueError(f"repeats must be >= 1, got {repeats}")
    if not method.timed:
        return method.fn(buffers), 0.0
    h, w = buffers["color"].shape[:2]
    out = method.fn(buffers)
    seconds = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        out = method.fn(buffers)
        seconds.append(time.perf_counter() - t0)
    return out, statistics.median(seconds) / (h * w / 1e6)
