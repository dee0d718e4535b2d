"""Paired comparison of two methods on the same items and tiles: the mean relMSE difference and
the ratio of mean relMSEs, each with a two-stage bootstrap 95% interval (numpy, seeded).

The reference's noise is an offset shared by both methods on every pixel, so it cancels in the
difference; what is left to decide is whether the difference is larger than the spread over
scenes' content. Each resample draws items with replacement, then tiles with replacement within
each drawn item (a hierarchical bootstrap: tiles of one item are not independent of each other);
percentile intervals.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

#: Bootstrap resamples, confidence level and seed of every paired interval.
RESAMPLES, CONFIDENCE, SEED = 2000, 0.95, 0


@dataclass(frozen=True)
class Paired:
    """``diff``: mean of method - reference over every (item, tile); ``ratio``: mean(method) /
    mean(reference); each with its (low, high) bootstrap interval."""

    diff: float
    diff_ci: tuple[float, float]
    ratio: float
    ratio_ci: tuple[float, float]


def _interval(values: np.ndarray) -> tuple[float, float]:
    alpha = (1.0 - CONFIDENCE) / 2
    low, high = np.nanquantile(values, [alpha, 1.0 - alpha])
    return float(low), float(high)


def paired_bootstrap(method: np.ndarray, reference: np.ndarray, resamples: int = RESAMPLES, seed: int = SEED
                     ) -> Paired:
    """Paired comparison of ``method`` against ``reference``, each (N items, T tiles) relMSE of the
    same items and tiles (module doc). A reference mean of 0 gives a NaN ratio."""
    m, r = np.asarray(method, dtype=np.float64), np.asarray(reference, dtype=np.float64)
    if m.shape != r.shape or m.ndim != 2 or m.size == 0:
        raise ValueError(f"expected two (items, tiles) arrays of one shape, got {m.shape} and {r.shape}")
    rng = np.random.default_rng(seed)
    n, t = m.shape
    items = rng.integers(0, n, size=(resamples, n, 1))
    tiles = rng.integers(0, t, size=(resamples, n, t))
    m_means, r_means = m[items, tiles].mean(axis=(1, 2)), r[items, tiles].mean(axis=(1, 2))
    with np.errstate(divide="ignore", invalid="ignore"):
        ratios = np.where(r_means > 0, m_means / r_means, np.nan)
        ratio = float(m.mean() / r.mean()) if r.mean() > 0 else float("nan")
    return Paired(float((m - r).mean()), _interval(m_means - r_means), ratio, _interval(ratios))
