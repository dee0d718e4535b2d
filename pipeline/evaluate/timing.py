"""Timing of methods at a stated image size, every method the same way.

On evaluation-sized images (64 x 64) a method's time is mostly fixed overhead, so every method is
timed once more on one larger input: an item tiled to ``size`` x ``size`` pixels (its buffers and
half buffers repeated, then cropped). By then every method has run on every evaluation input in
this process; each method then gets ``WARMUP`` untimed runs on the timing input (first-call
costs at that size: allocations, kernels) and ``repeats`` timed runs (at least ``MIN_REPEATS``),
on the same threads (the evaluation's ``threads``): the median and quartiles of those.
"""
from __future__ import annotations

import math
import time

import numpy as np

from pipeline.score.method import Buffers, Method
from pipeline.store.item import Item
from schemas.report import MethodTiming

#: Untimed runs before the timed ones, and the fewest timed runs a figure may come from.
WARMUP, MIN_REPEATS = 1, 5


def tiled_item(item: Item, size: int) -> Item:
    """``item`` with every half buffer (L, H, W, C) and the reference repeated over the image
    plane and cropped to ``size`` x ``size``."""
    h, w = item.reference.shape[:2]
    reps = (math.ceil(size / h), math.ceil(size / w))

    def tile(a: np.ndarray) -> np.ndarray:
        out = np.tile(a, (1, *reps, 1)) if a.ndim == 4 else np.tile(a, (*reps, 1))
        return np.ascontiguousarray(out[..., :size, :size, :])

    halves = {name: {k: tile(v) for k, v in bufs.items()} for name, bufs in item.halves.items()}
    return Item(item.index, list(item.ladder), halves, tile(item.reference), dict(item.attrs))


def time_method(method: Method, buffers: Buffers, repeats: int = MIN_REPEATS) -> MethodTiming:
    """``method`` on ``buffers``: ``WARMUP`` untimed runs, then ``repeats`` (>= ``MIN_REPEATS``)
    timed ones; median and quartiles of their wall times in seconds per megapixel. An untimed
    method (the noisy input) is not run: all zeros."""
    if repeats < MIN_REPEATS:
        raise ValueError(f"need repeats >= {MIN_REPEATS} (a median of fewer runs hides the spread), got {repeats}")
    if not method.timed:
        return MethodTiming(median=0.0, q1=0.0, q3=0.0, runs=0)
    h, w = np.shape(buffers["color"])[:2]
    for _ in range(WARMUP):
        method.fn(buffers)
    seconds = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        method.fn(buffers)
        seconds.append(time.perf_counter() - t0)
    q1, median, q3 = (float(v) / (h * w / 1e6) for v in np.percentile(seconds, [25, 50, 75]))
    return MethodTiming(median=median, q1=q1, q3=q3, runs=repeats)
