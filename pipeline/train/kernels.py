"""Per-pixel kernel application (kernel-predicting reconstruction, seed §4.3.2).

Kernels are (N, k*k, H, W): channel j = dy * k + dx weights the neighbour at offset
(dy - k // 2, dx - k // 2), the order of ``F.unfold``. Colour is linear (N, 3, H, W).
"""
from __future__ import annotations

import math

import torch
import torch.nn.functional as F


def softmax_kernels(logits: torch.Tensor) -> torch.Tensor:
    """(N, k*k, H, W) logits -> positive weights summing to 1 over each pixel's kernel."""
    return torch.softmax(logits, dim=1)


def apply_kernels(color: torch.Tensor, kernels: torch.Tensor, padding: str = "reflect") -> torch.Tensor:
    """out[n, c, y, x] = sum_j kernels[n, j, y, x] * color[n, c, y + oy_j, x + ox_j], outside pixels
    from ``padding`` ('reflect' or 'replicate'; reflect needs H and W > k // 2, else replicate is used)."""
    n, c, h, w = color.shape
    k = math.isqrt(kernels.shape[1])
    if k * k != kernels.shape[1] or k % 2 == 0:
        raise ValueError(f"kernels have {kernels.shape[1]} channels; expected k*k for an odd k")
    r = k // 2
    if padding == "reflect" and min(h, w) <= r:
        padding = "replicate"
    padded = F.pad(color, (r, r, r, r), mode=padding)
    neighbours = F.unfold(padded, k).view(n, c, k * k, h, w)
    return (neighbours * kernels.unsqueeze(1)).sum(dim=2)
