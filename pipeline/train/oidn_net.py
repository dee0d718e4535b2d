"""OIDN's network as a pipeline model (the second family beside KPCN): buffers in, linear colour
out, OIDN's own input and output processing around its U-Net (``pipeline.oidn``).

``OidnNet(name)`` maps sanitised buffers name -> (N, 3, H, W) (``input_buffers``: colour, then
albedo and normal as the network's input set has them) to the denoised linear HDR colour
(N, 3, H, W): colour x autoexposure -> PU transfer; albedo clamped to [0, 1]; normal clamped to
[-1, 1] then x 0.5 + 0.5; zero-padded to the U-Net's alignment; U-Net; clamped >= 0, inverse PU,
/ autoexposure (``pipeline.oidn.transfer.encode`` / ``decode``). The autoexposure is the whole
image's: ``whole_image`` adds it as the ``exposure`` plane (N, 1, H, W) before tiling, so every
tile uses the same scale, and a training patch carries its image's (N, 1, 1, 1) from the patch
store (scaled by its own instead, a patch of a dark corner would be brightened as OIDN never
brightens it); without one, each input's own autoexposure is used. ``stock(name)``
holds OIDN's shipped weights.
"""
from __future__ import annotations

from collections.abc import Mapping

import torch
from torch import nn

from pipeline.oidn.network import ALIGNMENT, UNet, from_weights
from pipeline.oidn.transfer import PU, autoexposure, decode, encode
from pipeline.oidn.weights import stock_weights
from schemas.oidn import OIDN_NETWORKS

#: Pixels an output pixel reads at most (rounded up), over the three sizes: four poolings and
#: two to three convs per level (OIDN's receptive field is below 2 x 128 + 1).
RADIUS = 128


class OidnNet(nn.Module):
    """OIDN network ``name`` (``schemas.oidn.OIDN_NETWORKS``) on pipeline buffers; randomly
    initialised (``stock`` loads OIDN's weights)."""

    def __init__(self, name: str):
        super().__init__()
        spec = OIDN_NETWORKS[name]
        self.name, self.spec = name, spec
        #: The raw buffers ``forward`` reads.
        self.input_buffers = spec.buffers
        self.unet = UNet(3 * len(spec.buffers), spec.size)
        self.alignment, self.radius = ALIGNMENT, RADIUS

    @classmethod
    def stock(cls, name: str) -> OidnNet:
        """The network with OIDN's shipped weights of ``name``, found in the installed library."""
        net = cls(name)
        net.unet.load_state_dict(from_weights(stock_weights(name)).state_dict())
        return net

    def whole_image(self, buffers: Mapping[str, torch.Tensor]) -> dict[str, torch.Tensor]:
        """``buffers`` plus the ``exposure`` plane (N, 1, H, W) of the whole image's colour."""
        color = buffers["color"]
        plane = autoexposure(color).view(-1, 1, 1, 1).expand(-1, 1, *color.shape[-2:])
        return {**buffers, "exposure": plane.contiguous()}

    def forward(self, b: Mapping[str, torch.Tensor]) -> torch.Tensor:
        color = b["color"]
        scale = b["exposure"][:, 0, 0, 0] if "exposure" in b else autoexposure(color)
        aux = {name: b[name] if name in self.input_buffers else None for name in ("albedo", "normal")}
        x = encode(color, PU, scale, aux["albedo"], aux["normal"])
        return decode(self.unet(x), PU, scale, tuple(color.shape[-2:]))

