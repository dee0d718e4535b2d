"""Network bodies (Vogels 2016, §4.2, §7): the m x n block network and an OIDN-style U-Net.

Both map standardised features (N, C_in, H, W) to (N, out_channels, H, W) and state ``radius``
(how many pixels away an output can read, an upper bound) and ``alignment`` (H and W must be
multiples of it). Convs zero-pad (inside the conv, no padded copy); ReLUs and residual sums run in
place on fresh conv outputs (autograd-safe: a conv's backward does not read its output).
"""
from __future__ import annotations

import torch
import torch.nn.functional as F
from torch import nn


def conv(cin: int, cout: int, k: int = 3) -> nn.Conv2d:
    """k x k conv, 'same' size with zero padding."""
    return nn.Conv2d(cin, cout, k, padding=k // 2)


class Block(nn.Module):
    """f(x) = convs with a ReLU between them; output ReLU(x + f(x)) if ``residual`` else ReLU(f(x)).
    'basic': 3x3 C -> C, 3x3 C -> C. 'bottleneck' (Vogels 2016, §7, ResNet's lower internal width):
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
        for c in self.convs[:-1]:
            h = torch.relu_(c(h))
        h = self.convs[-1](h)
        if self.residual:
            h += x
        return torch.relu_(h)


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
        h = torch.relu_(self.head(x))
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

        self.enc = nn.ModuleList([conv(cin, w(32)), conv(w(32), w(32)), conv(w(32), w(48)), conv(w(48), w(64)),
                                  conv(w(64), w(80)), conv(w(80), w(96)), conv(w(96), w(96))])
        self.dec = nn.ModuleList([conv(w(96) + w(64), w(112)), conv(w(112), w(112)),
                                  conv(w(112) + w(48), w(96)), conv(w(96), w(96)),
                                  conv(w(96) + w(32), w(64)), conv(w(64), w(64)),
                                  conv(w(64) + cin, w(64)), conv(w(64), w(32))])
        self.out_channels = w(32)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        h = torch.relu_(self.enc[1](torch.relu_(self.enc[0](x))))
        skips = [x]
        for conv_ in self.enc[2:5]:
            h = F.max_pool2d(h, 2)
            skips.append(h)
            h = torch.relu_(conv_(h))
        h = F.max_pool2d(h, 2)
        h = torch.relu_(self.enc[6](torch.relu_(self.enc[5](h))))
        for level in range(4):
            h = torch.cat([F.interpolate(h, scale_factor=2.0, mode="nearest"), skips.pop()], dim=1)
            h = torch.relu_(self.dec[2 * level + 1](torch.relu_(self.dec[2 * level](h))))
        return h
