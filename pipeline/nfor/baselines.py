"""Classical full-buffer baselines next to NFOR: a Gaussian blur and plain NL-means on the colour.
Images are (H, W, 3) float32 linear HDR in and out; they run on the CPU."""
from __future__ import annotations

import math

import numpy as np
import torch
import torch.nn.functional as tf

from pipeline.nfor.nlmeans import nlmeans_filter
from pipeline.nfor.params import NlMeansParams

#: Rousselle et al.'s NL-means on the colour, guided by itself: 7x7 patches, 19x19 window.
NLMEANS_PARAMS = NlMeansParams(patch_radius=3, window_radius=9, k=0.5)


def _tensor(img: np.ndarray) -> torch.Tensor:
    return torch.from_numpy(np.ascontiguousarray(img, dtype=np.float32)).permute(2, 0, 1)[None]


def _image(x: torch.Tensor) -> np.ndarray:
    return x[0].permute(1, 2, 0).numpy().astype(np.float32)


def gaussian_denoise(color: np.ndarray, sigma: float) -> np.ndarray:
    """Separable Gaussian blur of std ``sigma`` pixels (kernel radius ceil(3 sigma), edges
    replicated)."""
    radius = max(1, math.ceil(3 * sigma))
    taps = torch.exp(-torch.arange(-radius, radius + 1, dtype=torch.float32) ** 2 / (2 * sigma * sigma))
    taps = (taps / taps.sum()).repeat(3, 1, 1)  # (3, 1, 2r + 1), one per channel
    with torch.no_grad():
        x = tf.pad(_tensor(color), (radius, radius, radius, radius), mode="replicate")
        x = tf.conv2d(x, taps[:, :, None, :], groups=3)
        x = tf.conv2d(x, taps[:, :, :, None], groups=3)
    return _image(x)


def nlmeans_denoise(color: np.ndarray, color_var: np.ndarray, params: NlMeansParams = NLMEANS_PARAMS,
                    tile: int = 32) -> np.ndarray:
    """NL-means of the colour with the Rousselle distance on itself (``color_var``: the variance
    of its pixel mean), one weight per pixel pair shared by the channels (their minimum)."""
    with torch.no_grad():
        x = _tensor(color)
        return _image(nlmeans_filter(x, x, _tensor(color_var), params, tile, joint=True))
