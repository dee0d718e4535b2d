"""Classical full-buffer baselines next to NFOR: a Gaussian blur and plain NL-means on the colour.
Images are (H, W, 3) float32 linear HDR in and out; they run on the CPU."""
from __future__ import annotations

import math

import numpy as np
import torch
from scipy.ndimage import gaussian_filter

from pipeline.nfor.nlmeans import nlmeans_filter
from pipeline.nfor.params import NlMeansParams

#: Rousselle et al.'s NL-means on the colour, guided by itself: 7x7 patches, 19x19 window.
NLMEANS_PARAMS = NlMeansParams(patch_radius=3, window_radius=9, k=0.5)


def _tensor(img: np.ndarray) -> torch.Tensor:
    return torch.from_numpy(np.ascontiguousarray(img, dtype=np.float32)).permute(2, 0, 1)[None]


def _image(x: torch.Tensor) -> np.ndarray:
    return x[0].permute(1, 2, 0).numpy().astype(np.float32)


def gaussian_denoise(color: np.ndarray, sigma: float) -> np.ndarray:
    """Gaussian blur of std ``sigma`` pixels over the two image axes (kernel radius ceil(3 sigma),
    edges replicated), ``scipy.ndimage.gaussian_filter``; (H, W, C) float32 in and out."""
    radius = max(1, math.ceil(3 * sigma))
    return gaussian_filter(np.asarray(color, dtype=np.float32), sigma, mode="nearest", radius=radius, axes=(0, 1))


def nlmeans_denoise(color: np.ndarray, color_var: np.ndarray, params: NlMeansParams = NLMEANS_PARAMS,
                    tile: int = 32) -> np.ndarray:
    """NL-means of the colour with the Rousselle distance on itself (``color_var``: the variance
    of its pixel mean), one weight per pixel pair shared by the channels (their minimum)."""
    with torch.no_grad():
        x = _tensor(color)
        return _image(nlmeans_filter(x, x, _tensor(color_var), params, tile, joint=True))
