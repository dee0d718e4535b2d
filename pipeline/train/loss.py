"""Training losses on linear HDR (N, 3, H, W) tensors, ``x`` the prediction, ``y`` the reference
(Vogels 2016, table 4.1, §4.4.2): per-pixel MSE, L1, relative MSE (MrSE) and MAPE, averaged over pixels
and channels; structured 1 - SSIM and 1 - MS-SSIM (``ssim``)."""
from __future__ import annotations

from collections.abc import Callable

import torch

from pipeline.train.ssim import ms_ssim, ssim

EPS = 1e-2
LossFn = Callable[[torch.Tensor, torch.Tensor], torch.Tensor]


def mse(x: torch.Tensor, y: torch.Tensor) -> torch.Tensor:
    return ((x - y) ** 2).mean()


def l1(x: torch.Tensor, y: torch.Tensor) -> torch.Tensor:
    return (x - y).abs().mean()


def relmse(x: torch.Tensor, y: torch.Tensor, eps: float = EPS) -> torch.Tensor:
    """Relative MSE: mean((x - y)^2 / (y^2 + eps)), without sbmc's factor 0.5."""
    return ((x - y) ** 2 / (y * y + eps)).mean()


def mape(x: torch.Tensor, y: torch.Tensor, eps: float = EPS) -> torch.Tensor:
    """Mean absolute percentage error: mean(|x - y| / (|y| + eps))."""
    return ((x - y).abs() / (y.abs() + eps)).mean()


LOSSES: dict[str, LossFn] = {
    "mse": mse, "l1": l1, "relmse": relmse, "mape": mape,
    "ssim": lambda x, y: 1 - ssim(x, y), "msssim": lambda x, y: 1 - ms_ssim(x, y),
}
