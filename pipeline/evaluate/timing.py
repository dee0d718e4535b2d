"""Timing of methods at a stated image size.

On evaluation-sized images (64 x 64) a method's time is mostly fixed overhead, so every method is
timed once more on one larger input: an item tiled to ``size`` x ``size`` pixels (its buffers and
half buffers repeated, then cropped). By then every method has run on every evaluation input in
this process, so first-call costs (imports, thread pools, kernels) are paid; the figure is the
median of up to ``repeats`` runs, stopping once ``budget_s`` is spent (always one run).
"""
from __future__ import annotations

import math
import statistics
import time

import numpy as np

from pipeline.score.method import Buffers, Method
from pipeline.store.item import Item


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


def time_method(method: Method, buffers: Buffers, repeats: int, budget_s: float) -> float:
    """Median wall time of ``method`` on ``buffers`` in seconds per megapixel, over up to
    ``repeats`` runs (stopping once ``budget_s`` seconds are spent; at least one); 0.0 for an
    untimed method (the noisy input), which is not run."""
    if repeats < 1 or budget_s < 0:
        raise ValueError(f"need repeats >= 1 and budget_s >= 0, got {repeats}, {budget_s}")
    if not method.timed:
        return 0.0
    h, w = np.shape(buffers["color"])[:2]
    seconds: list[float] = []
    while len(seconds) < repeats and (not seconds or sum(seconds) < budget_s):
        t0 = time.perf_counter()
        method.fn(buffers)
        seconds.append(time.perf_counter() - t0)
    return statistics.median(seconds) / (h * w / 1e6)
