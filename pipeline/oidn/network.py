"""OIDN's U-Net in torch, in its three sizes, with OIDN's tensor names (``enc_conv0.weight``, ...).

All convolutions are 3x3 (padding 1) followed by ReLU; 2x2 max pooling after each of the four
encoder levels; nearest 2x upsampling before each decoder level, whose first conv sees
``concat(upsampled, skip)`` (skips: pool3, pool2, pool1, then the network input). The last conv
(3 outputs) has a ReLU in the large network only, as in OIDN's training code; OIDN's runtime
clamps the output at 0 anyway. Input (N, C_in, H, W) float32 in OIDN's transferred space with H
and W multiples of ``ALIGNMENT``; output (N, 3, H, W). Widths (RenderKit/oidn ``training/model.py``):

- small: encoder 32 32 32 32 32, decoder 64 64 64/32 32/32 (~0.32 M parameters);
- default: encoder 32 48 64 80 96, decoder 112 96 64/64 64/32 (~0.92 M);
- large: encoder 64 96 128 192 256 (two convs per level), decoder 192 128 96 64 (~3.84 M).
"""
from __future__ import annotations

from collections.abc import Mapping
from typing import Literal, get_args

import numpy as np
import torch
import torch.nn.functional as F
from torch import nn

Size = Literal["small", "default", "large"]
SIZES: tuple[str, ...] = get_args(Size)
#: H and W of the network input must be multiples of this (four 2x2 poolings).
ALIGNMENT = 16
OUT_CHANNELS = 3

#: One conv: (name, input channels, output channels); a level: its convs in order.
Level = list[tuple[str, int, int]]


def _base_plan(ic: int, e: tuple[int, ...], d: tuple[int, ...]) -> tuple[list[Level], Level, list[Level]]:
    """Encoder levels, bottleneck and decoder levels of the small / default U-Net."""
    d4, d3, d2a, d2b, d1a, d1b = d
    encoder = [[("enc_conv0", ic, e[0]), ("enc_conv1", e[0], e[0])], [("enc_conv2", e[0], e[1])],
               [("enc_conv3", e[1], e[2])], [("enc_conv4", e[2], e[3])]]
    bottleneck = [("enc_conv5a", e[3], e[4]), ("enc_conv5b", e[4], e[4])]
    decoder = [[("dec_conv4a", e[4] + e[2], d4), ("dec_conv4b", d4, d4)],
               [("dec_conv3a", d4 + e[1], d3), ("dec_conv3b", d3, d3)],
               [("dec_conv2a", d3 + e[0], d2a), ("dec_conv2b", d2a, d2b)],
               [("dec_conv1a", d2b + ic, d1a), ("dec_conv1b", d1a, d1b), ("dec_conv0", d1b, OUT_CHANNELS)]]
    return encoder, bottleneck, decoder


def _large_plan(ic: int) -> tuple[list[Level], Level, list[Level]]:
    """Encoder levels, bottleneck and decoder levels of the large U-Net."""
    e, d = (64, 96, 128, 192, 256), (192, 128, 96, 64)
    inputs = (ic,) + e[:3]
    encoder = [[(f"enc_conv{i + 1}a", inputs[i], e[i]), (f"enc_conv{i + 1}b", e[i], e[i])] for i in range(4)]
    bottleneck = [("enc_conv5a", e[3], e[4]), ("enc_conv5b", e[4], e[4])]
    below, skips = (e[4],) + d[:3], (e[2], e[1], e[0], ic)
    decoder = [[(f"dec_conv{4 - i}a", below[i] + skips[i], d[i]), (f"dec_conv{4 - i}b", d[i], d[i])]
               for i in range(4)]
    decoder[-1].append(("dec_conv1c", d[3], OUT_CHANNELS))
    return encoder, bottleneck, decoder


def plan(in_channels: int, size: Size) -> tuple[list[Level], Level, list[Level]]:
    """The layers of OIDN's U-Net of ``size`` on ``in_channels`` inputs: encoder levels (each
    followed by a pool), bottleneck, decoder levels (each after an upsample and a concat)."""
    if size == "small":
        return _base_plan(in_channels, (32, 32, 32, 32, 32), (64, 64, 64, 32, 32, 32))
    if size == "default":
        return _base_plan(in_channels, (32, 48, 64, 80, 96), (112, 96, 64, 64, 64, 32))
    if size == "large":
        return _large_plan(in_channels)
    raise ValueError(f"size must be one of {SIZES}, got {size!r}")


class UNet(nn.Module):
    """OIDN's U-Net of ``size`` on ``in_channels`` (3 colour, 6 +albedo, 9 +normal) inputs;
    ``forward``: (N, in_channels, H, W) -> (N, 3, H, W), H and W multiples of ``ALIGNMENT``."""

    def __init__(self, in_channels: int, size: Size = "default"):
        super().__init__()
        self.in_channels, self.size = in_channels, size
        encoder, bottleneck, decoder = plan(in_channels, size)
        for name, cin, cout in (conv for level in (*encoder, bottleneck, *decoder) for conv in level):
            self.add_module(name, nn.Conv2d(cin, cout, 3, padding=1))
        self.encoder = [[name for name, _, _ in level] for level in encoder]
        self.bottleneck = [name for name, _, _ in bottleneck]
        self.decoder = [[name for name, _, _ in level] for level in decoder]
        #: The output conv; ReLU after it in the large network only (OIDN's training code).
        self.last, self.final_relu = self.decoder[-1][-1], size == "large"

    def _convs(self, x: torch.Tensor, names: list[str]) -> torch.Tensor:
        for name in names:
            x = getattr(self, name)(x)
            if name != self.last or self.final_relu:
                x = F.relu(x)
        return x

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        if x.shape[-2] % ALIGNMENT or x.shape[-1] % ALIGNMENT:
            raise ValueError(f"input H, W {tuple(x.shape[-2:])} must be multiples of {ALIGNMENT}: pad them "
                             "(pipeline.oidn.transfer.pad)")
        x = x.contiguous(memory_format=torch.channels_last)
        skips = [x]
        for level in self.encoder:
            x = F.max_pool2d(self._convs(x, level), 2, 2)
            skips.append(x)
        x = self._convs(skips.pop(), self.bottleneck)
        for level in self.decoder:
            x = torch.cat((F.interpolate(x, scale_factor=2, mode="nearest"), skips.pop()), 1)
            x = self._convs(x, level)
        return x.contiguous()


def size_of(tensors: Mapping[str, np.ndarray]) -> tuple[int, Size]:
    """(input channels, size) of OIDN U-Net weights ``tensors`` (name -> array), from their
    names and shapes."""
    if "enc_conv1a.weight" in tensors:
        return int(tensors["enc_conv1a.weight"].shape[1]), "large"
    if "enc_conv0.weight" not in tensors or "enc_conv2.weight" not in tensors:
        raise ValueError("weights hold neither enc_conv0 nor enc_conv1a: not an OIDN U-Net")
    small = tensors["enc_conv2.weight"].shape[0] == 32
    return int(tensors["enc_conv0.weight"].shape[1]), "small" if small else "default"


def from_weights(tensors: Mapping[str, np.ndarray]) -> UNet:
    """The U-Net that ``tensors`` (OIDN names -> fp16/fp32 arrays, e.g. ``read_tza`` of a weight
    file) describe, its parameters float32."""
    in_channels, size = size_of(tensors)
    model = UNet(in_channels, size)
    expected = model.state_dict()
    if set(tensors) != set(expected):
        raise ValueError(f"{size} U-Net weights must hold exactly {sorted(expected)}; missing "
                         f"{sorted(set(expected) - set(tensors))}, extra {sorted(set(tensors) - set(expected))}")
    for name, value in expected.items():
        if tuple(tensors[name].shape) != tuple(value.shape):
            raise ValueError(f"weight {name!r} has shape {tuple(tensors[name].shape)}, the {size} U-Net on "
                             f"{in_channels} inputs needs {tuple(value.shape)}")
    model.load_state_dict({k: torch.from_numpy(np.asarray(v, np.float32)) for k, v in tensors.items()})
    return model


def to_weights(model: UNet) -> dict[str, np.ndarray]:
    """``model``'s parameters by OIDN name (encoder to decoder, weight before bias), float32 arrays."""
    return {k: v.detach().cpu().float().numpy().copy() for k, v in model.state_dict().items()}
