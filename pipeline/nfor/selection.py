"""Bandwidth candidates, their MSE estimates and the per-pixel selection between them (Bitterli et al. 2016, §5.3)."""
from __future__ import annotations

import torch

from pipeline.nfor.buffers import HalfPair
from pipeline.nfor.nlmeans import nlmeans_filter
from pipeline.nfor.params import NforParams
from pipeline.nfor.regression import collaborative_regression
from pipeline.nfor.solve import SolveStats


def bandwidth_candidates(pair: HalfPair, features: torch.Tensor,
                         params: NforParams) -> tuple[list[torch.Tensor], SolveStats]:
    """Per bandwidth k in ``params.bandwidths``, both halves' colours regressed crosswise: half A
    on half B's prefiltered ``features`` (2, D, H, W) with weights from B's colour and variance,
    and vice versa. Returns one (2, 3, H, W) pair per k and the solver's counts."""
    other = pair.swapped()
    return collaborative_regression(pair.color, other.color, other.color_var, features.flip(0),
                                    params.regression_patch_radius, params.regression_window_radius,
                                    params.bandwidths, params.ridge, params.tile)


def mse_estimate(pair: HalfPair, filtered: torch.Tensor) -> torch.Tensor:
    """Per-pixel, per-channel MSE estimate (1, 3, H, W) of the average of a candidate pair
    ``filtered`` (2, 3, H, W): each filtered half against the other noisy half, less that half's
    variance, averaged, less the filtered halves' residual variance (B^ - A^)^2 / 4. Unbiased,
    so noisy and possibly negative: ``selection_map`` smooths it."""
    other = pair.swapped()
    per_half = (other.color - filtered).square() - other.color_var
    return per_half.mean(dim=0, keepdim=True) - (filtered[1:] - filtered[:1]).square() / 4


def selection_map(mses: list[torch.Tensor], pair: HalfPair, params: NforParams) -> torch.Tensor:
    """Weight (1, 3, H, W) in [0, 1] of the second candidate: both MSE estimates (1, 3, H, W) are
    NL-means filtered (``params.mse_filter``, guide: the full-buffer colour and its variance),
    the binary map "second candidate has the lower MSE" is built and filtered the same way."""
    color = pair.color.mean(dim=0, keepdim=True)
    var = pair.color_var.sum(dim=0, keepdim=True) / 4

    first, second = nlmeans_filter(torch.cat(mses, dim=1), color, var, params.mse_filter, params.tile).chunk(2, dim=1)
    return nlmeans_filter((second < first).to(color.dtype), color, var, params.mse_filter, params.tile)


def blend(candidates: list[torch.Tensor], selection: torch.Tensor) -> torch.Tensor:
    """Both halves' first-pass result (2, 3, H, W): the candidates mixed by ``selection``."""
    return torch.lerp(candidates[0], candidates[1], selection)
