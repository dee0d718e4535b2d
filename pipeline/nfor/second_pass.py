"""Second filter pass (Bitterli et al. 2016, §5.4): one more regression from the first pass's halves."""
from __future__ import annotations

import torch

from pipeline.nfor.nlmeans import nlmeans_filter
from pipeline.nfor.params import NforParams
from pipeline.nfor.regression import collaborative_regression
from pipeline.nfor.solve import SolveStats


def _mean_and_variance(pair: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
    """(2, C, H, W) -> the halves' mean (1, C, H, W) and its variance estimate (B - A)^2 / 4."""
    return pair.mean(dim=0, keepdim=True), (pair[1:] - pair[:1]).square() / 4


def second_pass(first_pass: torch.Tensor, features: torch.Tensor,
                params: NforParams) -> tuple[torch.Tensor, SolveStats]:
    """Final colour (1, 3, H, W) from the first-pass halves (2, 3, H, W) and the prefiltered
    features (2, D, H, W): features become the halves' mean with variance (B - A)^2 / 4, NL-means
    filtered by themselves (``params.final_features``); the colour becomes the halves' mean, and
    is regressed on them with weights from itself (``params.final_bandwidth``). The weights use
    (B - A)^2 / 2, the variance of one half, as the regression's other-half guide does."""
    feats, feats_var = _mean_and_variance(features)
    feats = nlmeans_filter(feats, feats, feats_var, params.final_features, params.tile)
    color, color_var = _mean_and_variance(first_pass)
    (final,), stats = collaborative_regression(color, color, 2 * color_var, feats, params.regression_patch_radius,
                                               params.regression_window_radius, (params.final_bandwidth,),
                                               params.ridge, params.tile)
    return final, stats
