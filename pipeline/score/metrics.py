"""Image quality metrics of a test image ``x`` against a reference ``y``, by name in ``METRICS``.

Inputs are (H, W, 3) linear HDR arrays (any float dtype; computed in float64), same shape. Every
metric is a per-pixel map (the channels averaged) reduced by ``trimmed_mean``: with ``trim`` = t
the floor(t * n) smallest and largest of the n per-pixel values are dropped (t = 0: plain mean).

- ``relmse`` = (x - y)^2 / (y^2 + 0.01), ``mse`` = (x - y)^2, ``mape`` = |x - y| / (|y| + 0.01),
  on linear values.
- ``ssim`` and ``psnr`` are computed on ``metric_tonemap`` (``clip(x, 0, 1) ** (1/2.2)``), data
  range 1. SSIM is scikit-image's ``structural_similarity`` (Wang et al. 2004: Gaussian window,
  sigma 1.5, K1 = 0.01, K2 = 0.03, population covariances), its per-pixel map averaged over
  channels and trimmed over pixels at least 5 from the border (untrimmed: scikit-image's mean).
- ``psnr`` = 10 log10(1 / MSE) of the tone-mapped images, capped at ``PSNR_CAP_DB`` so identical
  images stay finite in JSON.
- ``flip`` is HDR-FLIP (Andersson et al. 2021, ``flip_evaluator``) on a fixed exposure range
  (``FlipConfig``), ACES tone mapper; negative values are clipped to 0 first (FLIP's domain).
"""
from __future__ import annotations

import importlib
import os
import sys
from collections.abc import Callable, Iterable
from types import ModuleType

import numpy as np
from skimage.metrics import structural_similarity

from pipeline.core.tonemap import metric_tonemap
from schemas.run import FlipConfig

EPS = 0.01
PSNR_CAP_DB = 100.0
SSIM_SIGMA = 1.5
SSIM_RADIUS = 5  # int(3.5 * sigma + 0.5): the window is 11 x 11


def _import_flip() -> ModuleType:
    """``flip_evaluator`` with its bundled OpenMP runtime at one thread (it reads
    ``OMP_NUM_THREADS`` once, when loaded; the variable is restored afterwards, so torch is not
    affected): on evaluation-sized images more threads gain little, and on a loaded shared CPU
    spinning OpenMP workers made each call 6-10x slower (measured at 64 x 64)."""
    if "flip_evaluator" in sys.modules:
        return sys.modules["flip_evaluator"]
    before = os.environ.get("OMP_NUM_THREADS")
    os.environ["OMP_NUM_THREADS"] = "1"
    try:
        return importlib.import_module("flip_evaluator")
    finally:
        if before is None:
            del os.environ["OMP_NUM_THREADS"]
        else:
            os.environ["OMP_NUM_THREADS"] = before


flip_evaluator = _import_flip()


def _pair(x: np.ndarray, y: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    x, y = np.asarray(x, dtype=np.float64), np.asarray(y, dtype=np.float64)
    if x.shape != y.shape or x.ndim != 3:
        raise ValueError(f"expected two (H, W, C) images of one shape, got {x.shape} and {y.shape}")
    return x, y


def trimmed_mean(values: np.ndarray, trim: float) -> float:
    """Mean of ``values`` (flattened) without its floor(trim * n) smallest and largest entries
    (``scipy.stats.trim_mean`` semantics); ``trim`` in [0, 0.5)."""
    if not 0.0 <= trim < 0.5:
        raise ValueError(f"trim must be in [0, 0.5), got {trim}")
    v = np.asarray(values, dtype=np.float64).ravel()
    k = int(trim * v.size)
    if k:
        v = np.partition(v, (k, v.size - k - 1))[k : v.size - k]
    return float(v.mean())


def trim_keep(values: np.ndarray, trim: float) -> np.ndarray:
    """Bool mask of ``values``' shape: the entries ``trimmed_mean`` keeps (all but the
    floor(trim * n) smallest and largest; ties broken by position)."""
    if not 0.0 <= trim < 0.5:
        raise ValueError(f"trim must be in [0, 0.5), got {trim}")
    v = np.asarray(values).ravel()
    keep = np.ones(v.size, dtype=bool)
    k = int(trim * v.size)
    if k:
        order = np.argsort(v, kind="stable")
        keep[order[:k]] = keep[order[v.size - k:]] = False
    return keep.reshape(np.shape(values))


def relmse_map(x: np.ndarray, y: np.ndarray) -> np.ndarray:
    """(H, W) per-pixel relMSE of ``x`` against reference ``y``, channels averaged."""
    x, y = _pair(x, y)
    return ((x - y) ** 2 / (y**2 + EPS)).mean(axis=-1)


def tile_means(values: np.ndarray, keep: np.ndarray, grid: int) -> list[float]:
    """Mean of (H, W) ``values`` over the ``keep`` pixels of each tile of a ``grid`` x ``grid``
    split (rows, then columns, as equal as ``np.array_split`` makes them); a tile without a kept
    pixel gives its plain mean."""
    out = []
    for rows in np.array_split(np.arange(values.shape[0]), grid):
        for cols in np.array_split(np.arange(values.shape[1]), grid):
            tile, mask = values[np.ix_(rows, cols)], keep[np.ix_(rows, cols)]
            out.append(float(tile[mask].mean() if mask.any() else tile.mean()))
    return out


def relative_squared_error(d: np.ndarray, y: np.ndarray, trim: float = 0.0) -> float:
    """Trimmed mean of d^2 / (y^2 + 0.01): an error image ``d`` relative to reference ``y``."""
    d, y = _pair(d, y)
    return trimmed_mean((d**2 / (y**2 + EPS)).mean(axis=-1), trim)


def relmse(x: np.ndarray, y: np.ndarray, trim: float = 0.0) -> float:
    """Relative MSE of ``x`` against reference ``y`` (linear values)."""
    x, y = _pair(x, y)
    return relative_squared_error(x - y, y, trim)


def mse(x: np.ndarray, y: np.ndarray, trim: float = 0.0) -> float:
    """Mean squared error of ``x`` against reference ``y`` (linear values)."""
    x, y = _pair(x, y)
    return trimmed_mean(((x - y) ** 2).mean(axis=-1), trim)


def mape(x: np.ndarray, y: np.ndarray, trim: float = 0.0) -> float:
    """Mean absolute percentage error (as a fraction) of ``x`` against reference ``y``."""
    x, y = _pair(x, y)
    return trimmed_mean((np.abs(x - y) / (np.abs(y) + EPS)).mean(axis=-1), trim)


def psnr(x: np.ndarray, y: np.ndarray, trim: float = 0.0) -> float:
    """PSNR in dB of tone-mapped ``x`` against tone-mapped ``y`` (peak 1), at most ``PSNR_CAP_DB``."""
    x, y = _pair(x, y)
    err = trimmed_mean(((metric_tonemap(x) - metric_tonemap(y)) ** 2).mean(axis=-1), trim)
    return PSNR_CAP_DB if err <= 10.0 ** (-PSNR_CAP_DB / 10.0) else float(10.0 * np.log10(1.0 / err))


def ssim(x: np.ndarray, y: np.ndarray, trim: float = 0.0) -> float:
    """Mean SSIM of tone-mapped ``x`` against tone-mapped ``y`` (scikit-image's map, channels
    averaged, ``SSIM_RADIUS`` border pixels dropped); images at least 11 x 11."""
    x, y = _pair(x, y)
    side = 2 * SSIM_RADIUS + 1
    if min(x.shape[:2]) < side:
        raise ValueError(f"SSIM needs images of at least {side} x {side}, got {x.shape[:2]}")
    _, full = structural_similarity(metric_tonemap(x), metric_tonemap(y), gaussian_weights=True, sigma=SSIM_SIGMA,
                                    use_sample_covariance=False, data_range=1.0, channel_axis=-1, full=True)
    r = SSIM_RADIUS
    return trimmed_mean(full[r:-r, r:-r].mean(axis=-1), trim)


def flip_map(x: np.ndarray, y: np.ndarray, cfg: FlipConfig) -> np.ndarray:
    """(H, W) HDR-FLIP error map of ``x`` against reference ``y``, values in [0, 1]."""
    x, y = _pair(x, y)
    if not (np.isfinite(x).all() and np.isfinite(y).all()):
        raise ValueError("FLIP needs finite images; replace non-finite values first")
    params = {"startExposure": cfg.start_exposure, "stopExposure": cfg.stop_exposure,
              "numExposures": cfg.exposures, "ppd": cfg.ppd}
    ref, test = (np.ascontiguousarray(np.maximum(a, 0.0), dtype=np.float32) for a in (y, x))
    err, _, _ = flip_evaluator.evaluate(ref, test, "HDR", applyMagma=False, computeMeanError=False,
                                        parameters=params)
    return np.asarray(err, dtype=np.float64).reshape(x.shape[:2])


def flip(x: np.ndarray, y: np.ndarray, cfg: FlipConfig, trim: float = 0.0) -> float:
    """Mean HDR-FLIP error of ``x`` against reference ``y`` (0: indistinguishable)."""
    return trimmed_mean(flip_map(x, y, cfg), trim)


#: Every metric by name: ``fn(x, y, trim, flip)`` -> the metric of finite ``x`` against ``y``.
METRICS: dict[str, Callable[[np.ndarray, np.ndarray, float, FlipConfig], float]] = {
    "relmse": lambda x, y, trim, _: relmse(x, y, trim),
    "mse": lambda x, y, trim, _: mse(x, y, trim),
    "mape": lambda x, y, trim, _: mape(x, y, trim),
    "ssim": lambda x, y, trim, _: ssim(x, y, trim),
    "psnr": lambda x, y, trim, _: psnr(x, y, trim),
    "flip": lambda x, y, trim, cfg: flip(x, y, cfg, trim),
}


def measure(x: np.ndarray, y: np.ndarray, names: Iterable[str], trim: float = 0.0,
            flip_cfg: FlipConfig = FlipConfig()) -> dict[str, float]:
    """The metrics ``names`` (keys of ``METRICS``) of finite ``x`` against ``y``, each trimmed by ``trim``."""
    return {name: METRICS[name](x, y, trim, flip_cfg) for name in names}
