"""Training losses on linear HDR (N, 3, H, W) tensors, ``x`` the prediction, ``y`` the reference
(Vogels 2016, table 4.1, §4.4.2): per-pixel MSE, L1, relative MSE (MrSE) and MAPE, averaged over pixels
and channels; structured 1 - SSIM and 1 - MS-SSIM (``ssim``). ``l1_msssim`` is OIDN's loss (its
training/loss.py, after Zhao et al. 2017): 0.16 L1 + 0.84 (1 - MS-SSIM) on the transferred images
(both scaled by the autoexposure of the whole noisy image a patch came from, then OIDN's PU transfer
curve, ``pipeline.oidn.transfer``);
``training_loss`` picks either kind by name."""
from __future__ import annotations

from collections.abc import Callable

import torch

from pipeline.oidn.transfer import PU, autoexposure
from pipeline.oidn.transfer import forward as transfer
from pipeline.train.ssim import ms_ssim, ms_ssim_mapped, ssim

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

#: OIDN's weights of its L1 and MS-SSIM terms.
L1_WEIGHT, MSSSIM_WEIGHT = 0.16, 0.84


def l1_msssim(x: torch.Tensor, y: torch.Tensor, exposure: torch.Tensor) -> torch.Tensor:
    """OIDN's loss of prediction ``x`` against reference ``y`` (N, 3, H, W) linear HDR, both
    transferred as OIDN transfers its input: x ``exposure`` (N,), PU curve."""
    xt, yt = transfer(x, PU, exposure), transfer(y, PU, exposure)
    return L1_WEIGHT * l1(xt, yt) + MSSSIM_WEIGHT * (1 - ms_ssim_mapped(xt, yt))


#: Losses on OIDN's transferred image: name -> fn(x, y, exposure).
TRANSFERRED_LOSSES = {"l1_msssim": l1_msssim}


def training_loss(name: str, x: torch.Tensor, batch: dict[str, torch.Tensor]) -> torch.Tensor:
    """Loss ``name`` (``LOSSES`` or ``TRANSFERRED_LOSSES``) of prediction ``x`` against
    ``batch['reference']``. A transferred loss scales by ``batch['exposure']`` (N, 1, 1, 1), the
    whole image's autoexposure each patch carries, else by the autoexposure of ``batch['color']``."""
    if name in TRANSFERRED_LOSSES:
        scale = batch["exposure"][:, 0, 0, 0] if "exposure" in batch else autoexposure(batch["color"])
        return TRANSFERRED_LOSSES[name](x, batch["reference"], scale)
    return LOSSES[name](x, batch["reference"])
