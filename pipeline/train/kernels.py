"""Per-pixel kernels (kernel-predicting reconstruction, Vogels 2016, §4.3.2): normalisation and application.

Kernels are (N, k*k, H, W): channel j = dy * k + dx weights the neighbour at offset
(dy - k // 2, dx - k // 2), the order of ``F.unfold``. Colour is linear (N, C, H, W).
"""
from __future__ import annotations

import math

import torch
import torch.nn.functional as F
from torch import nn

#: Floor of the L2 norm and of |sum| in the 'l2' and 'sum' normalisations.
NORM_EPS = 1e-6


def normalize_kernels(weights: torch.Tensor, mode: str) -> torch.Tensor:
    """(N, k*k, H, W) raw weights -> kernels. 'softmax' (eq. 4.13): positive, sum 1; 'l2' (eq. 4.14):
    unit L2 norm; 'sum': divided by their sum (sign kept, |sum| floored at ``NORM_EPS``)."""
    if mode == "softmax":
        return torch.softmax(weights, dim=1)
    if mode == "l2":
        return weights / weights.norm(dim=1, keepdim=True).clamp_min(NORM_EPS)
    if mode == "sum":
        s = weights.sum(dim=1, keepdim=True)
        return weights / torch.where(s < 0, s.clamp_max(-NORM_EPS), s.clamp_min(NORM_EPS))
    raise ValueError(f"unknown kernel normalisation {mode!r}; use softmax, l2 or sum")


class _ShiftAdd(torch.autograd.Function):
    """out = sum_j kernels[:, j] * padded shifted by tap j (an (N, C, H, W) crop), with a backward
    made of the same k*k shifted multiply-adds: autograd would record 2 k^2 nodes and keep k^2
    intermediate products, which at k = 21 costs more than the network."""

    @staticmethod
    def forward(ctx, padded: torch.Tensor, kernels: torch.Tensor, h: int, w: int) -> torch.Tensor:
        k = math.isqrt(kernels.shape[1])
        out = padded[..., :h, :w] * kernels[:, :1]
        for j in range(1, k * k):
            dy, dx = divmod(j, k)
            out.addcmul_(padded[..., dy:dy + h, dx:dx + w], kernels[:, j:j + 1])
        ctx.save_for_backward(padded, kernels)
        ctx.shape = (k, h, w)
        return out

    @staticmethod
    def backward(ctx, grad: torch.Tensor):
        padded, kernels = ctx.saved_tensors
        k, h, w = ctx.shape
        grad_padded = torch.zeros_like(padded) if ctx.needs_input_grad[0] else None
        grad_kernels = torch.empty_like(kernels) if ctx.needs_input_grad[1] else None
        for j in range(k * k):
            dy, dx = divmod(j, k)
            window = (..., slice(dy, dy + h), slice(dx, dx + w))
            if grad_kernels is not None:
                torch.sum(grad * padded[window], dim=1, out=grad_kernels[:, j])
            if grad_padded is not None:
                grad_padded[window].addcmul_(grad, kernels[:, j:j + 1])
        return grad_padded, grad_kernels, None, None


def apply_kernels(color: torch.Tensor, kernels: torch.Tensor, padding: str = "reflect") -> torch.Tensor:
    """out[n, c, y, x] = sum_j kernels[n, j, y, x] * color[n, c, y + oy_j, x + ox_j], outside pixels
    from ``padding`` ('reflect' or 'replicate'; reflect needs H and W > k // 2, else replicate is used).
    Computed as k*k shifted multiply-adds into one (N, C, H, W) output (no (N, C k*k, H, W) unfold),
    fastest with channels-first ``kernels`` (each tap reads one contiguous plane); the backward
    pass is the same loop (``_ShiftAdd``)."""
    h, w = color.shape[-2:]
    k = math.isqrt(kernels.shape[1])
    if k * k != kernels.shape[1] or k % 2 == 0:
        raise ValueError(f"kernels have {kernels.shape[1]} channels; expected k*k for an odd k")
    r = k // 2
    if padding == "reflect" and min(h, w) <= r:
        padding = "replicate"
    return _ShiftAdd.apply(F.pad(color, (r, r, r, r), mode=padding), kernels.contiguous(), h, w)


class KernelFilter(nn.Module):
    """``apply_kernels`` as a layer (so cost counting sees it): 2 k^2 FLOPs per channel and pixel."""

    def forward(self, color: torch.Tensor, kernels: torch.Tensor) -> torch.Tensor:
        return apply_kernels(color, kernels)
