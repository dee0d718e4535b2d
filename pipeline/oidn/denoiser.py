"""An OIDN network in torch: a U-Net (stock or fine-tuned weights) with its input set and OIDN's
own processing around it, so that it gives what OIDN's RT filter gives with those weights.

``OIDNNetwork.transferred`` is the differentiable path for training (its output and the input
scale, in the transferred space where OIDN's loss is computed); ``forward`` adds the inverse
transfer; ``denoise`` takes (H, W, 3) float32 linear HDR arrays and returns one. A clean-aux
network may carry ``prefilters`` (the albedo and normal networks that clean its auxiliaries
first, as OIDN recommends); without them its albedo and normal must already be clean.
"""
from __future__ import annotations

from collections.abc import Mapping

import numpy as np
import torch
from torch import nn

from pipeline.oidn import transfer
from pipeline.oidn.network import UNet, from_weights
from pipeline.oidn.weights import NETWORKS, stock_weights, transfer_of
from schemas.oidn import OidnNetwork

Images = Mapping[str, torch.Tensor]


class OIDNNetwork(nn.Module):
    """``spec`` (which OIDN network this is, or was fine-tuned from: inputs, size, HDR) and its
    ``model``; ``prefilters``: slot ('albedo', 'normal') -> network run on that buffer first."""

    def __init__(self, spec: OidnNetwork, model: UNet, prefilters: Mapping[str, OIDNNetwork] | None = None):
        super().__init__()
        if (model.in_channels, model.size) != (spec.in_channels, spec.size):
            raise ValueError(f"{spec.name} is a {spec.size} U-Net on {spec.in_channels} inputs; the model is "
                             f"a {model.size} one on {model.in_channels}")
        self.spec, self.model = spec, model
        self.prefilters = nn.ModuleDict(dict(prefilters or {}))

    @classmethod
    def stock(cls, name: str, prefilter: bool = False) -> OIDNNetwork:
        """OIDN's network ``name`` (a ``NETWORKS`` key) with its stock weights; ``prefilter``: a
        clean-aux network gets OIDN's albedo and normal networks of its size ('rt_alb', 'rt_nrm'
        or their large versions) as prefilters."""
        if name not in NETWORKS:
            raise KeyError(f"unknown OIDN network {name!r}; choose one of {', '.join(NETWORKS)}")
        spec = NETWORKS[name]
        prefilters = None
        if prefilter and spec.clean_aux:
            suffix = "_large" if spec.size == "large" else ""
            prefilters = {"albedo": cls.stock("rt_alb" + suffix), "normal": cls.stock("rt_nrm" + suffix)}
        return cls(spec, from_weights(stock_weights(name)), prefilters)

    def _inputs(self, images: Images) -> Images:
        missing = [slot for slot in self.spec.buffers if images.get(slot) is None]
        if missing:
            raise ValueError(f"OIDN network {self.spec.name} needs {', '.join(self.spec.buffers)}: "
                             f"pass {', '.join(missing)} too")
        out = {slot: images[slot] for slot in self.spec.buffers}
        for slot, net in self.prefilters.items():
            out[slot] = net({slot: out[slot]})
        return out

    def transferred(self, images: Images, scale: float | torch.Tensor | None = None
                    ) -> tuple[torch.Tensor, torch.Tensor]:
        """(network output (N, 3, H, W) in the transferred space, input scale (N,)) for
        ``images`` slot -> (N, 3, H, W) float32 linear (the ``spec.buffers``; others are ignored);
        ``scale``: OIDN's ``inputScale`` (None: autoexposure for HDR colour, else 1)."""
        images = self._inputs(images)
        main, *aux = self.spec.buffers
        scale = transfer.input_scale(images[main], transfer_of(self.spec), scale)
        x = transfer.encode(images[main], transfer_of(self.spec), scale, images.get("albedo") if aux else None,
                            images.get("normal") if "normal" in aux else None)
        return self.model(x)[..., :images[main].shape[-2], :images[main].shape[-1]], scale

    def forward(self, images: Images, scale: float | torch.Tensor | None = None) -> torch.Tensor:
        """The filtered image (N, 3, H, W) float32 linear, as OIDN outputs it."""
        y, scale = self.transferred(images, scale)
        return transfer.inverse(y, transfer_of(self.spec), scale)

    @torch.no_grad()
    def denoise(self, color: np.ndarray | None = None, albedo: np.ndarray | None = None,
                normal: np.ndarray | None = None) -> np.ndarray:
        """Filter (H, W, 3) float32 linear images (those of ``spec.buffers``; the rest are ignored)
        on the model's device; returns (H, W, 3) float32."""
        device = next(self.model.parameters()).device
        given = {"color": color, "albedo": albedo, "normal": normal}
        images = {slot: torch.from_numpy(np.ascontiguousarray(img, np.float32)).permute(2, 0, 1)[None].to(device)
                  for slot, img in given.items() if img is not None and slot in self.spec.buffers}
        return self.eval()(images)[0].permute(1, 2, 0).cpu().numpy()
