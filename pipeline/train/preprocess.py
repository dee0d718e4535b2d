"""Network inputs from raw buffers: the seed's "full colours" pre-processor (§4.1, §7) plus
per-channel standardisation with training-set statistics.

Raw buffers are linear HDR, name -> (H, W, C) or (N, H, W, C) float32 numpy; in torch they are
(N, C, H, W). Features, in channel order (``FEATURES``): log(1 + colour) (3), albedo (3), normal
(3), depth high-passed and made scale-free (1), visibility (1), relative variances
var / (mean^2 + 1e-2) averaged over channels for colour, albedo and visibility (3), normal
variance averaged over channels (1).
"""
from __future__ import annotations

from collections.abc import Callable, Iterable, Mapping
from dataclasses import dataclass

import numpy as np
import torch
import torch.nn.functional as F

#: Feature name -> channels, in network-input order.
FEATURES: dict[str, int] = {
    "log_color": 3, "albedo": 3, "normal": 3, "depth_highpass": 1, "visibility": 1,
    "color_relvar": 1, "albedo_relvar": 1, "visibility_relvar": 1, "normal_var": 1,
}
IN_CHANNELS = sum(FEATURES.values())
#: Raw buffers the features and the kernel application read.
INPUT_BUFFERS = ("color", "color_var", "albedo", "albedo_var", "normal", "normal_var", "depth", "visibility",
                 "visibility_var")
REL_EPS = 1e-2
DEPTH_SIGMA = 2.0
DEPTH_EPS = 1e-3


def to_tensors(buffers: Mapping[str, np.ndarray], names: Iterable[str],
               device: torch.device | str = "cpu") -> dict[str, torch.Tensor]:
    """Selected buffers (H, W, C) or (N, H, W, C) numpy -> (N, C, H, W) float32 tensors on ``device``."""
    out = {}
    for name in names:
        if name not in buffers:
            raise KeyError(f"buffer {name!r} missing; got {sorted(buffers)}")
        arr = np.asarray(buffers[name], dtype=np.float32)
        t = torch.from_numpy(arr[None] if arr.ndim == 3 else arr)
        out[name] = t.to(device).permute(0, 3, 1, 2).contiguous()
    return out


def sanitize(tensors: Mapping[str, torch.Tensor]) -> tuple[dict[str, torch.Tensor], int]:
    """Replace NaN and +-Inf by 0 in every tensor; returns (clean tensors, how many were replaced)."""
    clean, bad = {}, 0
    for name, t in tensors.items():
        finite = torch.isfinite(t)
        bad += int((~finite).sum())
        clean[name] = torch.where(finite, t, torch.zeros((), dtype=t.dtype, device=t.device))
    return clean, bad


def _gaussian_blur(x: torch.Tensor, sigma: float) -> torch.Tensor:
    """Separable Gaussian blur of (N, 1, H, W) with replicate padding."""
    r = int(3 * sigma)
    taps = torch.exp(-torch.arange(-r, r + 1, dtype=x.dtype, device=x.device) ** 2 / (2 * sigma**2))
    taps = taps / taps.sum()
    x = F.conv2d(F.pad(x, (r, r, 0, 0), mode="replicate"), taps.view(1, 1, 1, -1))
    return F.conv2d(F.pad(x, (0, 0, r, r), mode="replicate"), taps.view(1, 1, -1, 1))


def _relvar(var: torch.Tensor, mean: torch.Tensor) -> torch.Tensor:
    return (var.clamp_min(0) / (mean * mean + REL_EPS)).mean(dim=1, keepdim=True)


def features(b: Mapping[str, torch.Tensor]) -> torch.Tensor:
    """Unstandardised features (N, IN_CHANNELS, H, W) from sanitised (N, C, H, W) buffers.
    Depth becomes tanh((d - G(d)) / (G(d) + eps)), G a Gaussian of sigma 2 px: relative depth
    discontinuities, independent of scene scale; local, so a patch and its full image agree
    away from the patch border."""
    depth = b["depth"]
    smooth = _gaussian_blur(depth, DEPTH_SIGMA)
    parts = [
        torch.log1p(b["color"].clamp_min(0)),
        b["albedo"],
        b["normal"],
        torch.tanh((depth - smooth) / (smooth.abs() + DEPTH_EPS)),
        b["visibility"],
        _relvar(b["color_var"], b["color"]),
        _relvar(b["albedo_var"], b["albedo"]),
        _relvar(b["visibility_var"], b["visibility"]),
        b["normal_var"].clamp_min(0).mean(dim=1, keepdim=True),
    ]
    return torch.cat(parts, dim=1)


@dataclass
class Standardizer:
    """Per-channel (x - mean) / std; ``mean`` and ``std`` are (C,) float32."""

    mean: torch.Tensor
    std: torch.Tensor

    def __call__(self, x: torch.Tensor) -> torch.Tensor:
        shape = (1, -1, 1, 1)
        return (x - self.mean.to(x.device).view(shape)) / self.std.to(x.device).view(shape)

    def state(self) -> dict[str, list[float]]:
        return {"mean": self.mean.tolist(), "std": self.std.tolist()}

    @classmethod
    def from_state(cls, state: Mapping[str, list[float]]) -> "Standardizer":
        return cls(torch.tensor(state["mean"], dtype=torch.float32),
                   torch.tensor(state["std"], dtype=torch.float32))


def fit_standardizer(batches: Callable[[], Iterable[torch.Tensor]], min_std: float = 1e-6) -> Standardizer:
    """Mean and standard deviation per channel over every pixel of every (N, C, H, W) batch, in
    two passes (mean, then squared deviations) in float64. ``batches()`` must yield the same
    data each call. Channels with std < ``min_std`` (constant) get std 1."""
    total, count = None, 0
    for x in batches():
        s = x.double().sum(dim=(0, 2, 3))
        total = s if total is None else total + s
        count += x.numel() // x.shape[1]
    if total is None:
        raise ValueError("no batches to compute standardisation statistics from")
    mean = total / count
    ssd = torch.zeros_like(mean)
    for x in batches():
        ssd += ((x.double() - mean.to(x.device).view(1, -1, 1, 1)) ** 2).sum(dim=(0, 2, 3))
    std = (ssd / count).sqrt()
    std = torch.where(std < min_std, torch.ones_like(std), std)
    return Standardizer(mean.float().cpu(), std.float().cpu())


def network_inputs(buffers: Mapping[str, torch.Tensor],
                   standardizer: Standardizer) -> tuple[torch.Tensor, torch.Tensor, int]:
    """(standardised features (N, IN_CHANNELS, H, W), sanitised linear colour (N, 3, H, W), count
    of non-finite values replaced) from raw (N, C, H, W) buffers."""
    clean, bad = sanitize({k: buffers[k] for k in INPUT_BUFFERS})
    return standardizer(features(clean)), clean["color"], bad
