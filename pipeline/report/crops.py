"""Report crops: the window where the noisy input is worst, cut from every method's output, and
error heat maps to show beside them."""
from __future__ import annotations

import numpy as np
from matplotlib import colormaps

from pipeline.score.metrics import EPS


def worst_window(noisy: np.ndarray, reference: np.ndarray, size: int) -> tuple[int, int, int, int]:
    """(y0, y1, x0, x1) of the ``size`` x ``size`` window (clipped to the image) with the largest
    summed relative squared error of ``noisy`` (H, W, 3) against ``reference``; first on ties.
    Non-finite errors count as the largest finite one."""
    err = ((np.asarray(noisy, np.float64) - reference) ** 2 / (np.asarray(reference, np.float64) ** 2 + EPS)).mean(-1)
    finite = np.isfinite(err)
    err = np.where(finite, err, err[finite].max() if finite.any() else 0.0)
    h, w = err.shape
    sh, sw = min(size, h), min(size, w)
    s = np.pad(err.cumsum(0).cumsum(1), ((1, 0), (1, 0)))
    sums = s[sh:, sw:] - s[:-sh, sw:] - s[sh:, :-sw] + s[:-sh, :-sw]
    y0, x0 = np.unravel_index(int(np.argmax(sums)), sums.shape)
    return int(y0), int(y0) + sh, int(x0), int(x0) + sw


#: Range of the error heat maps: per-pixel relative squared error, log scale.
ERROR_MAP_RANGE = (1e-4, 1.0)


def error_map(output: np.ndarray, reference: np.ndarray) -> np.ndarray:
    """(H, W, 3) uint8 heat map (magma) of the per-pixel relative squared error of ``output``
    against ``reference`` (channels averaged), on a log scale over ``ERROR_MAP_RANGE``; a
    non-finite error is drawn as the top of the range."""
    out, ref = np.asarray(output, np.float64), np.asarray(reference, np.float64)
    err = ((out - ref) ** 2 / (ref**2 + EPS)).mean(-1)
    lo, hi = ERROR_MAP_RANGE
    err = np.where(np.isfinite(err), err, hi)
    t = (np.log10(np.clip(err, lo, hi)) - np.log10(lo)) / (np.log10(hi) - np.log10(lo))
    return (255 * colormaps["magma"](t)[..., :3]).round().astype(np.uint8)
