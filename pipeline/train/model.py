"""The configurable denoiser family: pre-processing, normalisation, body, reconstruction, scales.

``DenoisingNet(cfg)`` maps sanitised raw buffers name -> (N, C, H, W) (``input_buffers``: those of
``cfg.feature_set``) to the denoised linear colour (N, 3, H, W). Per scale: features (``preprocess``) -> ``Normalizer``
(buffers of the state dict, fitted before training) -> body (``BlockStack`` m x n network or
``UNet``) -> ``Reconstruction`` (kernel or direct, optionally factorised). With ``scales`` > 1 the
buffers form a Gaussian pyramid (variances through squared weights) and each scale has its own
network; 'sequential' (Vogels 2016, eq. 5.2) denoises the coarsest scale first and adds each scale's
up-sampled correction (output - input) to the next finer colour; 'parallel' (eq. 5.1) denoises
every scale alone and replaces each output's low frequencies by the coarser reconstruction.
Inputs are padded (replicate) to a multiple of ``alignment`` and the output cropped back.
"""
from __future__ import annotations

from collections.abc import Mapping

import torch
import torch.nn.functional as F
from torch import nn

from pipeline.train.blocks import BlockStack, UNet
from pipeline.train.filters import DOWN_RADIUS, downsample, upsample
from pipeline.train.normalize import Normalizer
from pipeline.train.preprocess import DEPTH_RADIUS, features, input_buffers
from pipeline.train.reconstruct import Reconstruction
from schemas.features import feature_layout
from schemas.run import TrainingConfig

Buffers = Mapping[str, torch.Tensor]


class ScaleNet(nn.Module):
    """The network of one scale: buffers -> features -> normalised -> body -> reconstruction."""

    def __init__(self, cfg: TrainingConfig):
        super().__init__()
        self.color_features, self.feature_set = cfg.color_features, cfg.feature_set
        cin = sum(feature_layout(cfg.color_features, cfg.feature_set).values())
        self.normalizer = Normalizer(cin)
        if cfg.backbone == "unet":
            self.body: BlockStack | UNet = UNet(cin, cfg.channels)
        else:
            self.body = BlockStack(cin, cfg.channels, cfg.blocks, cfg.repeats, cfg.block, cfg.residual)
        self.reconstruction = Reconstruction(self.body.out_channels, cfg)
        self.radius = DEPTH_RADIUS + self.body.radius + self.reconstruction.radius

    def features(self, b: Buffers) -> torch.Tensor:
        return features(b, self.color_features, self.feature_set)

    def forward(self, b: Buffers) -> torch.Tensor:
        """Normalisation and body run channels-last (N, H, W, C in memory: oneDNN's native conv
        layout, about twice as fast as channels-first on CPUs); the reconstruction head returns
        channels-first planes."""
        x = self.features(b).contiguous(memory_format=torch.channels_last)
        return self.reconstruction(self.body(self.normalizer(x)), b["color"], b["albedo"])


class DenoisingNet(nn.Module):
    def __init__(self, cfg: TrainingConfig):
        super().__init__()
        self.nets = nn.ModuleList(ScaleNet(cfg) for _ in range(cfg.scales))
        #: The raw buffers ``forward`` reads.
        self.input_buffers = input_buffers(cfg.feature_set)
        self.multiscale = cfg.multiscale
        self.alignment = 2 ** (cfg.scales - 1) * self.nets[0].body.alignment
        radius = self.nets[0].radius
        for _ in range(cfg.scales - 1):  # a finer scale reads a coarser output through D and U
            radius = self.nets[0].radius + 2 * (radius + 1) + DOWN_RADIUS
        #: Upper bound on how far (pixels) an output pixel reads its inputs.
        self.radius = radius

    def pyramid(self, buffers: Buffers) -> list[dict[str, torch.Tensor]]:
        """Buffers at every scale, finest first."""
        levels = [{k: buffers[k] for k in self.input_buffers}]
        for _ in range(len(self.nets) - 1):
            levels.append({k: downsample(v, variance=k.endswith("_var")) for k, v in levels[-1].items()})
        return levels

    def whole_image(self, buffers: Buffers) -> dict[str, torch.Tensor]:
        """Inputs computed once on the whole image before tiling: none (``pipeline.train.family``)."""
        return dict(buffers)

    def scale_features(self, buffers: Buffers) -> list[torch.Tensor]:
        """Unnormalised features of every scale (finest first), for fitting the normalisers."""
        return [net.features(b) for net, b in zip(self.nets, self.pyramid(buffers))]

    def forward(self, buffers: Buffers) -> torch.Tensor:
        h, w = buffers["color"].shape[-2:]
        a = self.alignment
        pad = (0, -w % a, 0, -h % a)
        levels = self.pyramid({k: F.pad(buffers[k], pad, mode="replicate") if any(pad) else buffers[k]
                               for k in self.input_buffers})
        if self.multiscale == "sequential":
            out = self.nets[-1](levels[-1])
            for net, fine, coarse in zip(self.nets[-2::-1], levels[-2::-1], levels[:0:-1]):
                size = fine["color"].shape[-2:]
                out = net({**fine, "color": fine["color"] + upsample(out - coarse["color"], size)})
        else:
            outs = [net(b) for net, b in zip(self.nets, levels)]
            out = outs[-1]
            for fine in outs[-2::-1]:
                size = fine.shape[-2:]
                out = fine - upsample(downsample(fine), size) + upsample(out, size)
        return out[..., :h, :w]
