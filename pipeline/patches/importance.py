"""Where patches are worth taking: a per-pixel importance map and its mean over patch windows.

The map (H, W) weighs colour noise and feature detail equally: 0.5 x the relative colour variance
plus 0.5 x the mean of the feature terms (relative albedo and visibility variance, normal
variance, and the gradient magnitudes of albedo, normal and relative depth), each term divided by
its image mean so that no term's units dominate. Noisy regions and edges score high, flat
converged regions low.
"""
from __future__ import annotations

from collections.abc import Mapping

import numpy as np

REL_EPS = 1e-2
DEPTH_EPS = 1e-3


def _relvar(var: np.ndarray, mean: np.ndarray) -> np.ndarray:
    return (var / (mean * mean + REL_EPS)).mean(axis=-1)


def _gradient(img: np.ndarray) -> np.ndarray:
    """(H, W, C) -> (H, W): channel-mean gradient magnitude (central differences)."""
    if min(img.shape[:2]) < 2:
        return np.zeros(img.shape[:2])
    gy, gx = np.gradient(img, axis=(0, 1))
    return np.sqrt(gy * gy + gx * gx).mean(axis=-1)


def _unit_mean(term: np.ndarray) -> np.ndarray:
    mean = term.mean()
    return term / mean if mean > 0 else np.zeros_like(term)


def importance_map(buffers: Mapping[str, np.ndarray]) -> np.ndarray:
    """(H, W) float64 >= 0 from full buffers name -> (H, W, C) (``Item.buffers(spp)``); non-finite
    values count as 0."""
    b = {k: np.nan_to_num(np.asarray(v, dtype=np.float64), nan=0.0, posinf=0.0, neginf=0.0)
         for k, v in buffers.items()}
    depth = b["depth"]
    feature_terms = [
        _relvar(b["albedo_var"], b["albedo"]),
        _relvar(b["visibility_var"], b["visibility"]),
        b["normal_var"].clip(min=0).mean(axis=-1),
        _gradient(b["albedo"]),
        _gradient(b["normal"]),
        _gradient(depth) / (np.abs(depth[..., 0]) + DEPTH_EPS),
    ]
    noise = _unit_mean(_relvar(b["color_var"].clip(min=0), b["color"]))
    detail = np.mean([_unit_mean(t) for t in feature_terms], axis=0)
    return 0.5 * noise + 0.5 * detail


def window_means(values: np.ndarray, size: int) -> np.ndarray:
    """Mean of (H, W) ``values`` over every size x size window: (H - size + 1, W - size + 1),
    entry (y, x) for the window with top-left (y, x). Summed-area table, float64."""
    table = np.zeros((values.shape[0] + 1, values.shape[1] + 1))
    table[1:, 1:] = values.cumsum(axis=0).cumsum(axis=1)
    s = size
    sums = table[s:, s:] - table[:-s, s:] - table[s:, :-s] + table[:-s, :-s]
    return sums / (s * s)
