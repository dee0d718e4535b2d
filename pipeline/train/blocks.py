"""Network bodies (seed §4.2, §7): the m x n block network and an OIDN-style U-Net.

Both map standardised features (N, C_in, H, W) to (N, out_channels, H, W) and state ``radius``
(how many pixels away an output can read, an upper bound) and ``alignment`` (H and W must be
multiples of it).
"""
from __future__ import annotations

import torch
import torch.nn.functional as F
from torch import nn


def conv(cin: int, cout: int, k: int = 3, padding_mode: str = "reflect") -> nn.Conv2d:
    return nn.Conv2d(cin, cout, k, padding=k // 2, padding_mode=padding_mode)


class Block(nn.Module):
    """f(x) = convs with a ReLU between them; output ReLU(x + f(x)) if ``residual`` else ReLU(f(x)).
    'basic': 3x3 C -> C, 3x3 C -> C. 'bottleneck' (seed §7, ResNet's lower internal width):
    1x1 C -> C/2, 3x3 C/2 -> C/2, 3x3 C/2 -> C/2, 1x1 C/2 -> C (64 -> 32 -> 32 -> 32 -> 64)."""

    radius = 2

    def __init__(self, channels: int, kind: str, residual: bool):
        super().__init__()
        if kind == "basic":
            shapes = [(channels, channels, 3), (channels, channels, 3)]
        else:
            half = channels // 2
            shapes = [(channels, half, 1), (half, half, 3), (half, half, 3), (half, channels, 1)]
        self.convs = nn.ModuleList(conv(*s) for s in shapes)
        self.residual = residual

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        h = x
        for i, c in enumerate(self.convs):
            h = c(h) if i == len(self.convs) - 1 else torch.relu(c(h))
        return torch.relu(x + h if self.residual else h)


class BlockStack(nn.Module):
    """An m x n network: 3x3 conv C_in -> C + ReLU, then ``repeats`` (m) passes through one
    multi-block of ``blocks`` (n) unique blocks; the passes share the multi-block's weights."""

    alignment = 1

    def __init__(self, cin: int, channels: int, blocks: int, repeats: int, kind: str, residual: bool):
        super().__init__()
        self.head = conv(cin, channels)
        self.blocks = nn.ModuleList(Block(channels, kind, residual) for _ in range(blocks))
        self.repeats = repeats
        self.out_channels = channels
        self.radius = 1 + repeats * blocks * Block.radius

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        h = torch.relu(self.head(x))
        for _ in range(self.repeats):
            for block in self.blocks:
                h = block(h)
        return h


class UNet(nn.Module):
    """OIDN's U-Net (its training/model.py) with widths scaled by ``channels`` / 32: encoder
    32, 32 | 48 | 64 | 80 | 96, 96, decoder 112, 112 | 96, 96 | 64, 64 | 64, 32, 2x2 max pooling,
    nearest up-sampling, skip concatenation, zero padding, ReLU after every conv. The head (the
    reconstruction's 1x1 conv) replaces OIDN's last 3x3 conv."""

    alignment = 16
    #: Deepest path, 1 px x the level's stride per 3x3 conv and per pooling, the coarse stride
    #: per up-sampling: convs 2+2+4+8+32+16+8+4+2, pools 1+2+4+8, up-sampling 16+8+4+2 = 123 px.
    radius = 123

    def __init__(self, cin: int, channels: int):
        super().__init__()

        def w(base: int) -> int:
            return max(1, round(base * channels / 32))

        def c(a: int, b: int) -> nn.Conv2d:
            return conv(a, b, padding_mode="zeros")

        self.enc = nn.ModuleList([c(cin, w(32)), c(w(32), w(32)), c(w(32), w(48)), c(w(48), w(64)),
                                  c(w(64), w(80)), c(w(80), w(96)), c(w(96), w(96))])
        self.dec = nn.ModuleList([c(w(96) + w(64), w(112)), c(w(112), w(112)),
                                  c(w(112) + w(48), w(96)), c(w(96), w(96)),
                                  c(w(96) + w(32), w(64)), c(w(64), w(64)),
                                  c(w(64) + cin, w(64)), c(w(64), w(32))])
        self.out_channels = w(32)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        h = torch.relu(self.enc[1](torch.relu(self.enc[0](x))))
        skips = [x]
        for conv_ in self.enc[2:5]:
            h = F.max_pool2d(h, 2)
            skips.append(h)
            h = torch.relu(conv_(h))
        h = F.max_pool2d(h, 2)
        h = torch.relu(self.enc[6](torch.relu(self.enc[5](h))))
        for level in range(4):
            h = torch.cat([F.interpolate(h, scale_factor=2.0, mode="nearest"), skips.pop()], dim=1)
            h = torch.relu(self.dec[2 * level + 1](torch.relu(self.dec[2 * level](h))))
        return h
