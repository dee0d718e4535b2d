"""Reconstruction (Vogels 2016, §4.3): from the body's features to a linear HDR colour (N, 3, H, W).

'kernel': a 1x1 conv predicts k*k weights per pixel, normalised (``kernels.normalize_kernels``)
and applied to the noisy colour. 'direct': a 1x1 conv predicts a correction of the noisy colour
in log (eq. 4.12) or, with gamma colour features, gamma space (eq. 4.11): decode(encode(c) + y).
With ``factorize`` (§4.3.3) the same is done separately for the irradiance c / (a + eps) and the
albedo a (its own kernel size), and the result is denoised irradiance x (denoised albedo + eps).
At initialisation kernels are box filters ('softmax', 'sum') or the identity ('l2'); direct
prediction returns its input.
"""
from __future__ import annotations

import torch
from torch import nn

from pipeline.train.kernels import KernelFilter, normalize_kernels
from pipeline.train.preprocess import decode_color, encode_color
from schemas.run import TrainingConfig

#: Albedo offset of the irradiance factorisation.
ALBEDO_EPS = 1e-2


class PointwiseConv(nn.Conv2d):
    """1x1 conv whose output is channels-first (N, C_out, H, W) whatever the input's layout: one
    matrix product (C_out, C_in) x (C_in, H W) per image. From the channels-last body this gives
    the kernel planes ``apply_kernels`` reads without a transposing copy."""

    def __init__(self, cin: int, cout: int):
        super().__init__(cin, cout, 1)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        n, _, h, w = x.shape
        weight = self.weight.view(1, self.out_channels, self.in_channels).expand(n, -1, -1)
        out = torch.baddbmm(self.bias.view(1, -1, 1), weight, x.flatten(2))
        return out.view(n, self.out_channels, h, w)


class Reconstruction(nn.Module):
    def __init__(self, cin: int, cfg: TrainingConfig):
        super().__init__()
        self.mode, self.norm, self.factorize = cfg.reconstruction, cfg.kernel_norm, cfg.factorize
        self.space = "gamma" if cfg.color_features == "gamma" else "log"
        factors = 2 if cfg.factorize else 1
        if self.mode == "kernel":
            self.splits = [cfg.kernel_size**2, cfg.albedo_kernel_size**2][:factors]
            self.radius = max(cfg.kernel_size, cfg.albedo_kernel_size if cfg.factorize else 1) // 2
            self.filter = KernelFilter()
        else:
            self.splits, self.radius = [3] * factors, 0
        self.head = PointwiseConv(cin, sum(self.splits))
        nn.init.zeros_(self.head.weight)
        nn.init.zeros_(self.head.bias)
        if self.mode == "kernel" and self.norm != "softmax":
            with torch.no_grad():
                for bias in torch.split(self.head.bias, self.splits):
                    if self.norm == "sum":
                        bias.fill_(1.0)
                    else:
                        bias[len(bias) // 2] = 1.0

    def forward(self, h: torch.Tensor, color: torch.Tensor, albedo: torch.Tensor) -> torch.Tensor:
        """``h`` (N, C, H, W) body features, noisy ``color`` and ``albedo`` (N, 3, H, W) linear."""
        targets = [color / (albedo + ALBEDO_EPS), albedo] if self.factorize else [color]
        outs = []
        for target, y in zip(targets, torch.split(self.head(h), self.splits, dim=1)):
            if self.mode == "kernel":
                outs.append(self.filter(target, normalize_kernels(y, self.norm)))
            else:
                outs.append(decode_color(encode_color(target, self.space) + y, self.space))
        return outs[0] * (outs[1] + ALBEDO_EPS) if self.factorize else outs[0]
