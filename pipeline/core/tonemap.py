"""Tone mapping of linear HDR images, for metrics and for display.

Two fixed curves, both on clamped values (no exposure search, no adaptive operator):

- ``metric_tonemap``: ``clip(x, 0, 1) ** (1 / 2.2)``, the pure 2.2 gamma that SSIM and PSNR are
  computed on (comparable across methods, items and runs; highlights above 1 are clipped).
- ``to_srgb8``: ``exposure * x`` clamped to [0, 1], encoded with the piecewise sRGB OETF
  (IEC 61966-2-1) and quantised to 8 bits, for PNG previews. Non-finite pixels are magenta.
"""
from __future__ import annotations

import numpy as np

#: Exponent of the metrics' tone map (also the training losses', ``pipeline.train.ssim``).
METRIC_GAMMA = 2.2
#: Display colour of a pixel with any non-finite channel (NaN or +-inf).
NONFINITE_RGB = np.array([255, 0, 255], dtype=np.uint8)


def metric_tonemap(img: np.ndarray) -> np.ndarray:
    """(H, W, C) linear HDR -> float64 in [0, 1]: ``clip(x, 0, 1) ** (1 / 2.2)``."""
    return np.clip(np.asarray(img, dtype=np.float64), 0.0, 1.0) ** (1.0 / METRIC_GAMMA)


def srgb_oetf(v: np.ndarray) -> np.ndarray:
    """sRGB encoding of linear values already in [0, 1] (same shape, float64)."""
    v = np.asarray(v, dtype=np.float64)
    return np.where(v <= 0.0031308, 12.92 * v, 1.055 * np.power(v, 1.0 / 2.4) - 0.055)


def to_srgb8(img: np.ndarray, exposure: float = 1.0) -> np.ndarray:
    """(H, W, 3) linear HDR -> (H, W, 3) uint8 sRGB. ``exposure`` is a linear multiplier applied
    before clamping to [0, 1]. Pixels with a non-finite channel become magenta."""
    img = np.asarray(img)
    if img.ndim != 3 or img.shape[-1] != 3:
        raise ValueError(f"expected an (H, W, 3) image, got shape {img.shape}")
    bad = ~np.isfinite(img).all(axis=-1)
    lin = np.clip(np.nan_to_num(img.astype(np.float64) * exposure, nan=0.0, posinf=0.0, neginf=0.0), 0.0, 1.0)
    out = np.rint(255.0 * srgb_oetf(lin)).astype(np.uint8)
    out[bad] = NONFINITE_RGB
    return out
