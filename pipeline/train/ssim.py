"""SSIM and MS-SSIM in torch, differentiable, on (N, 3, H, W) linear HDR images.

Both compare ``tonemap``ped images (the evaluation's clip(x, 0, 1)^(1/2.2), floored at
``TONEMAP_FLOOR`` to keep its gradient finite) with an 11 x 11 Gaussian window of sigma 1.5,
K1 = 0.01, K2 = 0.03 and data range 1. ``ssim`` averages over the pixels whose window lies inside
the image, which equals ``pipeline.score.metrics.ssim`` (needs H, W >= 11). ``ms_ssim``
(Wang et al. 2003) pads by reflection so any size works, and combines ``MS_WEIGHTS`` scales
(the KPCN thesis, Vogels 2016, uses 3), halving the resolution by 2x2 averaging between them;
``ms_ssim_mapped`` is the same on images already in [0, 1] (no tone map).
"""
from __future__ import annotations

import torch
import torch.nn.functional as F

from pipeline.core.tonemap import METRIC_GAMMA
from pipeline.train.filters import gaussian_taps, separable

SIGMA, RADIUS = 1.5, 5
K1, K2 = 0.01, 0.03
TONEMAP_FLOOR = 1e-4
#: Wang et al.'s first three scale weights, renormalised to sum to 1.
MS_WEIGHTS = (0.0448 / 0.6305, 0.2856 / 0.6305, 0.3001 / 0.6305)
MS_FLOOR = 1e-6


def tonemap(x: torch.Tensor) -> torch.Tensor:
    """``pipeline.core.tonemap.metric_tonemap`` in torch, floored at ``TONEMAP_FLOOR``."""
    return x.clamp(TONEMAP_FLOOR, 1.0).pow(1 / METRIC_GAMMA)


def _blur(x: torch.Tensor, pad: bool) -> torch.Tensor:
    """The SSIM window: reflect-padded (replicate on tiny images) with ``pad``, else valid only."""
    padding = ("reflect" if min(x.shape[-2:]) > RADIUS else "replicate") if pad else None
    return separable(x, gaussian_taps(SIGMA, RADIUS, x), padding=padding)


def _terms(x: torch.Tensor, y: torch.Tensor, pad: bool) -> tuple[torch.Tensor, torch.Tensor]:
    """(luminance map, contrast-structure map) of tone-mapped images."""
    ux, uy = _blur(x, pad), _blur(y, pad)
    vx = _blur(x * x, pad) - ux * ux
    vy = _blur(y * y, pad) - uy * uy
    vxy = _blur(x * y, pad) - ux * uy
    c1, c2 = K1**2, K2**2
    luminance = (2 * ux * uy + c1) / (ux * ux + uy * uy + c1)
    return luminance, (2 * vxy + c2) / (vx + vy + c2)


def ssim(x: torch.Tensor, y: torch.Tensor) -> torch.Tensor:
    """Mean SSIM of ``x`` against reference ``y`` over pixels, then channels and images."""
    luminance, cs = _terms(tonemap(x), tonemap(y), pad=False)
    return (luminance * cs).mean()


def ms_ssim(x: torch.Tensor, y: torch.Tensor) -> torch.Tensor:
    """Multi-scale SSIM over ``len(MS_WEIGHTS)`` scales: prod_j mean(cs_j)^w_j x mean(l_M)^w_M,
    per image and channel (terms floored at ``MS_FLOOR``: a finite gradient), averaged."""
    return ms_ssim_mapped(tonemap(x), tonemap(y))


def ms_ssim_mapped(x: torch.Tensor, y: torch.Tensor) -> torch.Tensor:
    """``ms_ssim`` of images already mapped to about [0, 1] (data range 1), e.g. OIDN's
    transferred images."""
    value = torch.ones(x.shape[:2], dtype=x.dtype, device=x.device)
    for j, weight in enumerate(MS_WEIGHTS):
        luminance, cs = _terms(x, y, pad=True)
        term = cs if j < len(MS_WEIGHTS) - 1 else luminance * cs
        value = value * term.mean(dim=(2, 3)).clamp_min(MS_FLOOR).pow(weight)
        if j < len(MS_WEIGHTS) - 1:
            x, y = (F.avg_pool2d(t, 2, ceil_mode=True) for t in (x, y))
    return value.mean()
