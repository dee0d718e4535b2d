"""Size and compute of a configuration: parameters and FLOPs per megapixel.

Counted by running the network once on a blank image and hooking its layers: every
``nn.Conv2d`` call costs 2 x (C_in / groups) x kh x kw x C_out FLOPs per output pixel (a
multiply-add is 2 FLOPs; biases are not counted) and every ``KernelFilter`` call 2 x k^2 per
channel and pixel. Element-wise work (feature transforms, normalisation, softmax, resampling,
pooling) is not counted. Parameters are summed over the distinct layers that ran, from their
shapes, so a weight-shared block counts once; a layer that never runs is not counted.
"""
from __future__ import annotations

from dataclasses import dataclass

import torch
from torch import nn

from pipeline.store.item import FEATURE_CHANNELS
from pipeline.train.family import build_model
from pipeline.train.kernels import KernelFilter
from schemas.run import TrainingConfig


@dataclass(frozen=True)
class Cost:
    params: int
    flops_per_mpx: float


def model_cost(cfg: TrainingConfig, side: int = 128) -> Cost:
    """Parameters and FLOPs per megapixel of ``cfg``'s network, measured on a side x side image
    (rounded up to the network's alignment)."""
    net = build_model(cfg)
    side = -(-side // net.alignment) * net.alignment
    flops = 0.0
    params: dict[int, int] = {}

    def conv_hook(m: nn.Conv2d, _inputs: tuple, out: torch.Tensor) -> None:
        nonlocal flops
        flops += 2.0 * (m.in_channels // m.groups) * m.kernel_size[0] * m.kernel_size[1] * out.numel()
        params[id(m)] = (m.in_channels // m.groups * m.kernel_size[0] * m.kernel_size[1] * m.out_channels
                         + (m.out_channels if m.bias is not None else 0))

    def kernel_hook(_m: KernelFilter, inputs: tuple, out: torch.Tensor) -> None:
        nonlocal flops
        flops += 2.0 * inputs[1].shape[1] * out.numel()

    hooks = [m.register_forward_hook(conv_hook if isinstance(m, nn.Conv2d) else kernel_hook)
             for m in net.modules() if isinstance(m, (nn.Conv2d, KernelFilter))]
    blank = {k: torch.zeros(1, FEATURE_CHANNELS[k.removesuffix("_var")], side, side) for k in net.input_buffers}
    with torch.no_grad():
        net(blank)
    for h in hooks:
        h.remove()
    return Cost(params=sum(params.values()), flops_per_mpx=flops * 1e6 / (side * side))
