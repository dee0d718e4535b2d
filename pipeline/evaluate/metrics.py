"""Image quality metrics of a test image ``x`` against a reference ``y``.

Inputs are (H, W, 3) linear HDR arrays (any float dtype; computed in float64), same shape.

- ``relmse`` = mean((x - y)^2 / (y^2 + 0.01)) over pixels and channels, on linear values.
- ``mape``   = mean(|x - y| / (|y| + 0.01)) over pixels and channels, on linear values.
- ``ssim`` and ``psnr`` are computed on ``metric_tonemap`` (``clip(x, 0, 1) ** (1/2.2)``), data
  range 1. SSIM follows Wang et al. 2004: 11x11 Gaussian window, sigma 1.5, K1 = 0.01,
  K2 = 0.03, population covariances, symmetric ("reflect") border handling, the mean taken over
  pixels at least 5 from the border, per channel, then over channels. This equals
  ``skimage.metrics.structural_similarity(gaussian_weights=True, sigma=1.5,
  use_sample_covariance=False, data_range=1, channel_axis=-1)``.
- ``psnr`` = 10 log10(1 / MSE), capped at ``PSNR_CAP_DB`` so identical images stay finite in JSON.
"""
from __future__ import annotations

import numpy as np

from pipeline.evaluate.tonemap import metric_tonemap

EPS = 0.01
PSNR_CAP_DB = 100.0
SSIM_SIGMA = 1.5
SSIM_RADIUS = 5  # int(3.5 * sigma + 0.5): the window is 11 x 11
SSIM_K1, SSIM_K2 = 0.01, 0.03


def _pair(x: np.ndarray, y: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    x, y = np.asarray(x, dtype=np.float64), np.asarray(y, dtype=np.float64)
    if x.shape != y.shape or x.ndim != 3:
        raise ValueError(f"expected two (H, W, C) images of one shape, got {x.shape} and {y.shape}")
    return x, y


def relmse(x: np.ndarray, y: np.ndarray) -> float:
    """Relative MSE of ``x`` against reference ``y`` (linear values)."""
    x, y = _pair(x, y)
    return float(np.mean((x - y) ** 2 / (y**2 + EPS)))


def mape(x: np.ndarray, y: np.ndarray) -> float:
    """Mean absolute percentage error (as a fraction) of ``x`` against reference ``y``."""
    x, y = _pair(x, y)
    return float(np.mean(np.abs(x - y) / (np.abs(y) + EPS)))


def psnr(x: np.ndarray, y: np.ndarray) -> float:
    """PSNR in dB of tone-mapped ``x`` against tone-mapped ``y`` (peak 1), at most ``PSNR_CAP_DB``."""
    x, y = _pair(x, y)
    mse = float(np.mean((metric_tonemap(x) - metric_tonemap(y)) ** 2))
    return PSNR_CAP_DB if mse <= 10.0 ** (-PSNR_CAP_DB / 10.0) else 10.0 * np.log10(1.0 / mse)


def _gaussian_kernel() -> np.ndarray:
    t = np.arange(-SSIM_RADIUS, SSIM_RADIUS + 1, dtype=np.float64)
    k = np.exp(-0.5 * (t / SSIM_SIGMA) ** 2)
    return k / k.sum()


def _blur(img: np.ndarray, kernel: np.ndarray) -> np.ndarray:
    """Separable Gaussian blur of (H, W, C) over H and W, symmetric padding; same shape."""
    r = len(kernel) // 2
    h, w = img.shape[:2]
    p = np.pad(img, ((r, r), (0, 0), (0, 0)), mode="symmetric")
    img = sum(k * p[i : i + h] for i, k in enumerate(kernel))
    p = np.pad(img, ((0, 0), (r, r), (0, 0)), mode="symmetric")
    return sum(k * p[:, i : i + w] for i, k in enumerate(kernel))


def ssim(x: np.ndarray, y: np.ndarray) -> float:
    """Mean SSIM of tone-mapped ``x`` against tone-mapped ``y``; images at least 11 x 11."""
    x, y = _pair(x, y)
    if min(x.shape[:2]) < 2 * SSIM_RADIUS + 1:
        side = 2 * SSIM_RADIUS + 1
        raise ValueError(f"SSIM needs images of at least {side} x {side}, got {x.shape[:2]}")
    x, y = metric_tonemap(x), metric_tonemap(y)
    k = _gaussian_kernel()
    ux, uy = _blur(x, k), _blur(y, k)
    vx = _blur(x * x, k) - ux * ux
    vy = _blur(y * y, k) - uy * uy
    vxy = _blur(x * y, k) - ux * uy
    c1, c2 = SSIM_K1**2, SSIM_K2**2
    s = (2 * ux * uy + c1) * (2 * vxy + c2) / ((ux**2 + uy**2 + c1) * (vx + vy + c2))
    r = SSIM_RADIUS
    return float(s[r:-r, r:-r].mean(axis=(0, 1)).mean())
