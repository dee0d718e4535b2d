"""Small kernel-predicting CNN (KPCN, Bako et al. 2017; residual blocks as in the seed §7).

features (N, C_in, H, W) -> 3x3 conv + ReLU -> ``blocks`` x [x + conv(ReLU(conv(x))), ReLU]
-> 1x1 conv to k*k logits -> softmax -> per-pixel k x k kernels on the noisy linear colour.
Every 3x3 conv pads by reflection, so the network runs on any H, W >= 2. The logits layer starts
at zero: the untrained network is a k x k box filter.
"""
from __future__ import annotations

import torch
from torch import nn

from pipeline.train.kernels import apply_kernels, softmax_kernels


def _conv3(cin: int, cout: int) -> nn.Conv2d:
    return nn.Conv2d(cin, cout, 3, padding=1, padding_mode="reflect")


class ResidualBlock(nn.Module):
    def __init__(self, channels: int):
        super().__init__()
        self.conv1 = _conv3(channels, channels)
        self.conv2 = _conv3(channels, channels)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return torch.relu(x + self.conv2(torch.relu(self.conv1(x))))


class KPCN(nn.Module):
    def __init__(self, in_channels: int, kernel_size: int = 5, blocks: int = 2, channels: int = 32):
        super().__init__()
        self.kernel_size = kernel_size
        self.head = _conv3(in_channels, channels)
        self.body = nn.Sequential(*(ResidualBlock(channels) for _ in range(blocks)))
        self.logits = nn.Conv2d(channels, kernel_size * kernel_size, 1)
        nn.init.zeros_(self.logits.weight)
        nn.init.zeros_(self.logits.bias)

    def kernels(self, features: torch.Tensor) -> torch.Tensor:
        """(N, C_in, H, W) standardised features -> (N, k*k, H, W) softmax-normalised kernels."""
        return softmax_kernels(self.logits(self.body(torch.relu(self.head(features)))))

    def forward(self, features: torch.Tensor, color: torch.Tensor) -> torch.Tensor:
        """Denoised linear colour (N, 3, H, W) from features and the noisy colour (N, 3, H, W)."""
        return apply_kernels(color, self.kernels(features))
