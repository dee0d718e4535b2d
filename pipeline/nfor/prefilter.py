"""Feature cross-prefiltering (Bitterli et al. 2016, §5.1)."""
from __future__ import annotations

import torch

from pipeline.nfor.buffers import HalfPair
from pipeline.nfor.nlmeans import nlmeans_filter
from pipeline.nfor.params import NforParams


def prefilter_features(pair: HalfPair, params: NforParams) -> torch.Tensor:
    """Each half's features NL-means filtered channel by channel with the *other* half's features
    and their variance as the guide (F=3, R=5, k=0.5 by default), so a half's filter does not
    depend on its own noise. Returns (2, D, H, W): row 0 filtered A, row 1 filtered B."""
    other = pair.swapped()
    return nlmeans_filter(pair.features, other.features, other.features_var, params.prefilter, params.tile)
