"""Network inputs from raw buffers: the pre-processors of the KPCN thesis (Vogels, "Kernel-
predicting convolutional networks for denoising Monte Carlo renderings", ETH 2016).

Raw buffers are linear HDR, name -> (H, W, C) or (N, H, W, C) float32 numpy; in torch they are
(N, C, H, W). The ``feature_set`` (``schemas.features.FEATURE_SETS``) says which buffers a network
reads and which features it computes, in channel order (``feature_layout``): the colour (3 or 6,
below), then each auxiliary feature by its function in ``AUX``: albedo (3), normal (3), depth
high-passed and made scale-free (1), visibility (1), relative variances var / (mean^2 + 1e-2)
averaged over channels for colour, albedo and visibility (3), and the normal variance summed over
XYZ (1; in [0, 1] for unit normals).

Colour, by ``color_features``: ``log`` log(1 + c) (eq. 4.1); ``gamma`` c^(1/2.2) ("full colours");
``decomposed`` clamp(c, 0, 1) and log(max(c, 1)): the range up to the white point kept linear,
the bright peaks compressed (eq. 4.2, "decomposed colours").
"""
from __future__ import annotations

from collections.abc import Callable, Iterable, Mapping

import numpy as np
import torch

from pipeline.train.filters import gaussian_taps, separable
from schemas.features import FEATURE_SETS

#: Every raw buffer a network may read (those of the richest feature set).
INPUT_BUFFERS = FEATURE_SETS["full"].buffers
REL_EPS = 1e-2
DEPTH_SIGMA, DEPTH_RADIUS = 2.0, 6
DEPTH_EPS = 1e-3
GAMMA = 2.2


def input_buffers(feature_set: str = "full") -> tuple[str, ...]:
    """The raw buffers a network of ``feature_set`` reads."""
    return FEATURE_SETS[feature_set].buffers


def to_tensors(buffers: Mapping[str, np.ndarray], names: Iterable[str],
               device: torch.device | str = "cpu") -> dict[str, torch.Tensor]:
    """Selected buffers (H, W, C) or (N, H, W, C) numpy -> (N, C, H, W) float32 tensors on
    ``device``; a per-patch value (N,) becomes (N, 1, 1, 1). The layout change happens in numpy:
    no small torch kernels, which cost more in thread start-up than in work on a busy CPU."""
    out = {}
    for name in names:
        if name not in buffers:
            raise KeyError(f"buffer {name!r} missing; got {sorted(buffers)}")
        arr = np.asarray(buffers[name], dtype=np.float32)
        arr = arr.reshape(-1, 1, 1, 1) if arr.ndim == 1 else arr[None] if arr.ndim == 3 else arr
        out[name] = torch.from_numpy(np.ascontiguousarray(np.moveaxis(arr, -1, 1))).to(device)
    return out


def sanitize(buffers: Mapping[str, np.ndarray]) -> tuple[dict[str, np.ndarray], int]:
    """Replace NaN and +-Inf by 0 in every float32 array; returns (clean arrays, how many were replaced)."""
    clean, bad = {}, 0
    for name, arr in buffers.items():
        arr = np.asarray(arr, dtype=np.float32)
        finite = np.isfinite(arr)
        n = arr.size - int(np.count_nonzero(finite))
        clean[name] = np.where(finite, arr, np.float32(0)) if n else arr
        bad += n
    return clean, bad


def encode_color(c: torch.Tensor, space: str) -> torch.Tensor:
    """Linear HDR -> ``space`` ('log': log(1 + c), 'gamma': c^(1/2.2)); negatives count as 0."""
    c = c.clamp_min(0)
    return torch.log1p(c) if space == "log" else c.pow(1 / GAMMA)


def decode_color(y: torch.Tensor, space: str) -> torch.Tensor:
    """Inverse of ``encode_color`` (eq. 4.12, 4.11) for predictions; log inputs are capped at 30
    (no overflow), gamma inputs floored at 0."""
    return torch.expm1(y.clamp_max(30)) if space == "log" else y.clamp_min(0).pow(GAMMA)


def _color(c: torch.Tensor, color_features: str) -> list[torch.Tensor]:
    if color_features == "decomposed":
        c = c.clamp_min(0)
        return [c.clamp_max(1), torch.log(c.clamp_min(1))]
    return [encode_color(c, color_features)]


def _relvar(var: torch.Tensor, mean: torch.Tensor) -> torch.Tensor:
    """(N, 1, H, W) channel mean of var / (mean^2 + eps), negative variances as 0."""
    rel = var.clamp_min(0).div_(mean.square().add_(REL_EPS))
    return rel if rel.shape[1] == 1 else rel.mean(dim=1, keepdim=True)


def _depth_highpass(b: Mapping[str, torch.Tensor]) -> torch.Tensor:
    """tanh((d - G(d)) / (G(d) + eps)), G a Gaussian of sigma 2 px (the thesis' eq. 4.3):
    relative depth discontinuities, independent of scene scale."""
    depth = b["depth"]
    smooth = separable(depth, gaussian_taps(DEPTH_SIGMA, DEPTH_RADIUS, depth))
    return torch.tanh_((depth - smooth).div_(smooth.abs().add_(DEPTH_EPS)))


#: Auxiliary feature name (``schemas.features.FeatureSet.aux``) -> how it is computed from the
#: buffers, (N, C, H, W) each.
AUX: dict[str, Callable[[Mapping[str, torch.Tensor]], torch.Tensor]] = {
    "albedo": lambda b: b["albedo"],
    "normal": lambda b: b["normal"],
    "depth_highpass": _depth_highpass,
    "visibility": lambda b: b["visibility"],
    "color_relvar": lambda b: _relvar(b["color_var"], b["color"]),
    "albedo_relvar": lambda b: _relvar(b["albedo_var"], b["albedo"]),
    "visibility_relvar": lambda b: _relvar(b["visibility_var"], b["visibility"]),
    "normal_var": lambda b: b["normal_var"].clamp_min(0).sum(dim=1, keepdim=True),
}


def features(b: Mapping[str, torch.Tensor], color_features: str = "log", feature_set: str = "full") -> torch.Tensor:
    """Unnormalised features (N, F, H, W), F = sum(``schemas.features.feature_layout``(color_features,
    feature_set).values()), from finite (N, C, H, W) buffers, in that layout's order. Every
    feature reads at most ``DEPTH_RADIUS`` pixels away."""
    aux = [AUX[name](b) for name in FEATURE_SETS[feature_set].aux]
    return torch.cat([*_color(b["color"], color_features), *aux], dim=1)
