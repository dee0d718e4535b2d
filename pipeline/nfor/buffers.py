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
    float32, linear; variances are of each half's per-pixel mean, the same for both rows (see
    ``to_pair``). ``depth_scale``: the depth
    (scene units) that was mapped to 1; ``nonfinite``: NaN/Inf input values that were zeroed."""

    color: torch.Tensor
    color_var: torch.Tensor
    features: torch.Tensor
    features_var: torch.Tensor
    depth_scale: float
    nonfinite: int = 0

    def swapped(self) -> HalfPair:
        """Rows exchanged: each half sees the other's buffers (the cross-filtering partner)."""
        return HalfPair(self.color.flip(0), self.color_var.flip(0), self.features.flip(0),
                        self.features_var.flip(0), self.depth_scale, self.nonfinite)


def _stack(a: dict[str, np.ndarray], b: dict[str, np.ndarray], names: list[str],
           device: torch.device) -> tuple[torch.Tensor, int]:
    """(2, sum of channels, H, W) float32 from (H, W, C) arrays of both halves, NaN/Inf zeroed,
    and how many were."""
    rows = [np.concatenate([np.asarray(h[n], dtype=np.float32) for n in names], axis=-1) for h in (a, b)]
    x = torch.from_numpy(np.stack(rows)).permute(0, 3, 1, 2).contiguous().to(device)
    bad = int((~torch.isfinite(x)).sum())
    return (torch.nan_to_num_(x, nan=0.0, posinf=0.0, neginf=0.0) if bad else x), bad


def to_pair(half_a: dict[str, np.ndarray], half_b: dict[str, np.ndarray], device: torch.device) -> HalfPair:
    """``Item.half`` dicts -> a ``HalfPair``. NaN/Inf values are zeroed and counted. Both halves
    get the average of their variance estimates: they hold equally many samples, so both estimate
    the same per-half variance, and the average has half the estimator noise (NFOR's convention:
    twice the variance of the full-buffer mean; relMSE about 4% lower than each half's own). Depth is
    divided by its maximum over both halves (so it lies in [0, 1], like the other features; 1
    when the image is empty) and its variance by the square of that."""
    for h, name in ((half_a, "A"), (half_b, "B")):
        missing = [n for f in ("color",) + FEATURES for n in (f, f + "_var") if n not in h]
        if missing:
            raise KeyError(f"half {name} lacks buffers {missing}; pass Item.half(...) dicts")
    if half_a["color"].shape != half_b["color"].shape:
        raise ValueError(f"halves differ in shape: {half_a['color'].shape} vs {half_b['color'].shape}")
    (color, bad_c), (color_var, bad_cv) = (_stack(half_a, half_b, [n], device) for n in ("color", "color_var"))
    features, bad_f = _stack(half_a, half_b, list(FEATURES), device)
    features_var, bad_fv = _stack(half_a, half_b, [f + "_var" for f in FEATURES], device)
    color_var, features_var = (v.mean(dim=0, keepdim=True).repeat(2, 1, 1, 1) for v in (color_var, features_var))
    depth_max = float(features[:, DEPTH_CHANNEL].max())
    scale = depth_max if depth_max > 0 else 1.0
    features[:, DEPTH_CHANNEL] /= scale
    features_var[:, DEPTH_CHANNEL] /= scale * scale
    return HalfPair(color, color_var, features, features_var, scale, bad_c + bad_cv + bad_f + bad_fv)
