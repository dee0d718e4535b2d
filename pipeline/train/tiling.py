"""Tiled inference: any image size at bounded memory, equal to running the whole image at once.

The image is padded (replicate, bottom/right) to a multiple of the network's alignment and cut
into ``tile`` x ``tile`` cores; each core is computed with a margin of the network's receptive
radius (rounded up to the alignment, clipped at the image) and only the core is kept. A core's
pixels then read exactly what they read in the whole image, so tiles agree with the untiled
result up to float rounding.
"""
from __future__ import annotations

from collections.abc import Callable, Mapping

import torch
import torch.nn.functional as F

Network = Callable[[dict[str, torch.Tensor]], torch.Tensor]


def _round_up(n: int, a: int) -> int:
    return -(-n // a) * a


def tiled(net: Network, buffers: Mapping[str, torch.Tensor], tile: int, radius: int, alignment: int,
          device: torch.device) -> torch.Tensor:
    """``net`` over buffers name -> (1, C, H, W) (on any device) in tiles; returns (1, 3, H, W)
    on the CPU. Each call of ``net`` sees at most (tile + 2 margin)^2 pixels on ``device``."""
    h, w = next(iter(buffers.values())).shape[-2:]
    hp, wp = _round_up(h, alignment), _round_up(w, alignment)
    padded = {k: F.pad(v, (0, wp - w, 0, hp - h), mode="replicate") if (hp, wp) != (h, w) else v
              for k, v in buffers.items()}
    core, margin = _round_up(max(tile, 1), alignment), _round_up(radius, alignment)
    out = torch.empty(1, 3, hp, wp)
    for y0 in range(0, hp, core):
        for x0 in range(0, wp, core):
            y1, x1 = min(y0 + core, hp), min(x0 + core, wp)
            ry0, rx0 = max(0, y0 - margin), max(0, x0 - margin)
            ry1, rx1 = min(hp, y1 + margin), min(wp, x1 + margin)
            region = {k: v[..., ry0:ry1, rx0:rx1].to(device) for k, v in padded.items()}
            result = net(region)
            out[..., y0:y1, x0:x1] = result[..., y0 - ry0:y1 - ry0, x0 - rx0:x1 - rx0].cpu()
    return out[..., :h, :w]
