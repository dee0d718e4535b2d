"""Warm timing of methods across many inputs, bounded in cost.

``methods.time_method`` warms a method up before every measurement; over dozens of (item, spp)
inputs that doubles the cost of slow methods (NL-means, NFOR). ``Timer`` warms each method once
per input shape, then times up to ``repeats`` runs per input, stopping early once ``budget_s``
has been spent on that input (always at least one timed run), and reports the median.
"""
from __future__ import annotations

import statistics
import time

import numpy as np

from pipeline.evaluate.methods import Buffers, Method


class Timer:
    def __init__(self, repeats: int = 3, budget_s: float = 1.0):
        if repeats < 1 or budget_s < 0:
            raise ValueError(f"need repeats >= 1 and budget_s >= 0, got {repeats}, {budget_s}")
        self.repeats, self.budget_s = repeats, budget_s
        self._warm: set[tuple[str, tuple[int, ...]]] = set()

    def run(self, method: Method, buffers: Buffers) -> tuple[np.ndarray, float]:
        """The output of ``method`` on ``buffers`` and its median warm wall time in seconds per
        megapixel (0.0 for an untimed method, which runs once)."""
        if not method.timed:
            return method.fn(buffers), 0.0
        shape = tuple(np.shape(buffers["color"]))
        if (method.name, shape) not in self._warm:
            method.fn(buffers)
            self._warm.add((method.name, shape))
        seconds: list[float] = []
        while len(seconds) < self.repeats and (not seconds or sum(seconds) < self.budget_s):
            t0 = time.perf_counter()
            out = method.fn(buffers)
            seconds.append(time.perf_counter() - t0)
        return out, statistics.median(seconds) / (shape[0] * shape[1] / 1e6)
