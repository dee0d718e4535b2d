"""Synthetic half buffers with known answers for the NFOR tests."""
from __future__ import annotations

import numpy as np

from pipeline.store.item import FEATURE_CHANNELS


def halves_from(truth: np.ndarray, albedo: np.ndarray, sigma: float, seed: int = 0,
                depth: np.ndarray | None = None) -> tuple[dict, dict]:
    """Two independent halves: colour = ``truth`` (H, W, 3) + N(0, sigma^2) per half with that
    variance; noise-free features (albedo (H, W, 3), unit normal +z, ``depth`` (default 2),
    visibility 1) with zero variance."""
    h, w, _ = truth.shape
    rng = np.random.default_rng(seed)
    feats = {"albedo": albedo, "normal": np.broadcast_to([0.0, 0.0, 1.0], (h, w, 3)),
             "depth": np.full((h, w, 1), 2.0) if depth is None else depth, "visibility": np.ones((h, w, 1))}
    out = []
    for _ in range(2):
        half = {"color": truth + rng.normal(0.0, sigma, truth.shape),
                "color_var": np.full(truth.shape, sigma * sigma)}
        for name in FEATURE_CHANNELS:
            if name != "color":
                half[name] = feats[name]
                half[name + "_var"] = np.zeros((h, w, FEATURE_CHANNELS[name]))
        out.append({k: np.ascontiguousarray(v, dtype=np.float32) for k, v in half.items()})
    return out[0], out[1]


def step_edge(size: int = 24, sigma: float = 0.1, seed: int = 0) -> tuple[dict, dict, np.ndarray]:
    """A noisy constant with a vertical step edge that the albedo feature shows exactly: colour
    0.2 left of column size // 2, 0.8 from it on. Returns (half_a, half_b, truth (H, W, 3))."""
    albedo = np.full((size, size, 3), 0.2)
    albedo[:, size // 2:] = 0.8
    return (*halves_from(albedo.copy(), albedo, sigma, seed), albedo.astype(np.float32))


def rel_mse(x: np.ndarray, ref: np.ndarray) -> float:
    return float(np.mean((x - ref) ** 2 / (ref ** 2 + 0.01)))
