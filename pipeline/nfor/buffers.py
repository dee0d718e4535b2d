"""Half buffers as torch tensors: a *pair* is (2, C, H, W) with row 0 half A and row 1 half B."""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import torch

from pipeline.store.item import FEATURE_CHANNELS

#: Features NFOR regresses on, each channel a scalar feature: D = 8.
FEATURES: tuple[str, ...] = ("albedo", "normal", "depth", "visibility")
#: Channel of the depth feature in a pair's ``features``.
DEPTH_CHANNEL = sum(FEATURE_CHANNELS[f] for f in FEATURES[:FEATURES.index("depth")])


@dataclass
class HalfPair:
    """``color``/``color_var`` (2, 3, H, W) and ``features``/``features_var`` (2, D, H, W),
    float32, linear; variances are of each half's per-pixel mean. ``depth_scale``: the depth
    (scene units) that was mapped to 1."""

    color: torch.Tensor
    color_var: torch.Tensor
    features: torch.Tensor
    features_var: torch.Tensor
    depth_scale: float

    def swapped(self) -> "HalfPair":
        """Rows exchanged: each half sees the other's buffers (the cross-filtering partner)."""
        return HalfPair(self.color.flip(0), self.color_var.flip(0), self.features.flip(0),
                        self.features_var.flip(0), self.depth_scale)


def _stack(a: dict[str, np.ndarray], b: dict[str, np.ndarray], names: list[str],
           device: torch.device) -> torch.Tensor:
    """(2, sum of channels, H, W) float32 from (H, W, C) arrays of both halves."""
    rows = [np.concatenate([np.asarray(h[n], dtype=np.float32) for n in names], axis=-1) for h in (a, b)]
    return torch.from_numpy(np.stack(rows)).permute(0, 3, 1, 2).contiguous().to(device)


def to_pair(half_a: dict[str, np.ndarray], half_b: dict[str, np.ndarray], device: torch.device) -> HalfPair:
    """``Item.half`` dicts -> a ``HalfPair``. Depth is divided by its maximum over both halves
    (so it lies in [0, 1], like the other features; 1 when the image is empty) and its variance
    by the square of that."""
    for h, name in ((half_a, "A"), (half_b, "B")):
        missing = [n for f in ("color",) + FEATURES for n in (f, f + "_var") if n not in h]
        if missing:
            raise KeyError(f"half {name} lacks buffers {missing}; pass Item.half(...) dicts")
    if half_a["color"].shape != half_b["color"].shape:
        raise ValueError(f"halves differ in shape: {half_a['color'].shape} vs {half_b['color'].shape}")
    depth_max = float(max(np.max(half_a["depth"]), np.max(half_b["depth"])))
    scale = depth_max if np.isfinite(depth_max) and depth_max > 0 else 1.0
    features = _stack(half_a, half_b, list(FEATURES), device)
    features_var = _stack(half_a, half_b, [f + "_var" for f in FEATURES], device)
    features[:, DEPTH_CHANNEL] /= scale
    features_var[:, DEPTH_CHANNEL] /= scale * scale
    return HalfPair(_stack(half_a, half_b, ["color"], device), _stack(half_a, half_b, ["color_var"], device),
                    features, features_var, scale)
