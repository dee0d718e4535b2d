"""Separable Gaussian filtering and the factor-2 resampling of multi-scale denoising (Vogels 2016, §5).

Tensors are (N, C, H, W); every channel is filtered alike, borders replicate (or as asked).
"""
from __future__ import annotations

import torch
import torch.nn.functional as F

#: Down-sampling pre-filter: Gaussian of sigma 1 px, radius 2.
DOWN_SIGMA, DOWN_RADIUS = 1.0, 2


def gaussian_taps(sigma: float, radius: int, like: torch.Tensor) -> torch.Tensor:
    """(2 radius + 1,) normalised Gaussian weights with ``like``'s dtype and device."""
    t = torch.arange(-radius, radius + 1, dtype=like.dtype, device=like.device)
    taps = torch.exp(-t * t / (2 * sigma * sigma))
    return taps / taps.sum()


def separable(x: torch.Tensor, taps: torch.Tensor, stride: int = 1, padding: str | None = "replicate"
              ) -> torch.Tensor:
    """Convolve W then H with the 1-D ``taps`` (odd length), then keep every ``stride``-th pixel:
    (N, C, ceil(H / stride), ceil(W / stride)) with ``padding`` ('replicate', 'reflect', ...);
    ``padding`` None keeps only the pixels whose window lies inside: (N, C, H - 2r, W - 2r)."""
    c, r = x.shape[1], len(taps) // 2

    def pad(t: torch.Tensor, sides: tuple[int, int, int, int]) -> torch.Tensor:
        return t if padding is None else F.pad(t, sides, mode=padding)

    x = F.conv2d(pad(x, (r, r, 0, 0)), taps.view(1, 1, 1, -1).expand(c, 1, 1, -1), stride=(1, stride), groups=c)
    return F.conv2d(pad(x, (0, 0, r, r)), taps.view(1, 1, -1, 1).expand(c, 1, -1, 1), stride=(stride, 1), groups=c)


def downsample(x: torch.Tensor, variance: bool = False) -> torch.Tensor:
    """Gaussian pre-filter, keep every other pixel. A variance of independent pixels goes through
    the squared weights (Vogels 2016, §5.2)."""
    taps = gaussian_taps(DOWN_SIGMA, DOWN_RADIUS, x)
    return separable(x, taps * taps if variance else taps, stride=2)


def upsample(x: torch.Tensor, size: tuple[int, int]) -> torch.Tensor:
    """Bilinear up-sampling to ``size`` (H, W)."""
    return F.interpolate(x, size=size, mode="bilinear", align_corners=False)
