"""Tiling and windows: blocks of output pixels, padded inputs, and every pixel's window of
neighbours as a strided view (no copy)."""
from __future__ import annotations

from collections.abc import Iterator

import torch
import torch.nn.functional as tf


def tiles(height: int, width: int, tile: int) -> Iterator[tuple[int, int, int, int]]:
    """(y0, y1, x0, x1) blocks of at most ``tile`` x ``tile`` pixels covering the image."""
    for y0 in range(0, height, tile):
        for x0 in range(0, width, tile):
            yield y0, min(height, y0 + tile), x0, min(width, x0 + tile)


def balanced_tile(height: int, width: int, tile: int, threads: int, smallest: int = 16) -> int:
    """``tile`` halved until the image has at least ``threads`` blocks (or the tile reaches
    ``smallest`` pixels), so no worker thread idles on an image of fewer blocks than threads: a
    64 x 64 image is one block of 64 but four of 32."""
    while tile > smallest and -(-height // tile) * -(-width // tile) < threads:
        tile = max(smallest, tile // 2)
    return tile


def pad(x: torch.Tensor, halo: int) -> torch.Tensor:
    """(N, C, H, W) -> (N, C, H + 2 halo, W + 2 halo), zeros outside the image."""
    return tf.pad(x, (halo, halo, halo, halo))


def replicate_pad(x: torch.Tensor, halo: int) -> torch.Tensor:
    """(N, C, H, W) -> (N, C, H + 2 halo, W + 2 halo), edge pixels repeated outside the image."""
    return tf.pad(x, (halo, halo, halo, halo), mode="replicate")


def window_view(x: torch.Tensor, window_radius: int) -> torch.Tensor:
    """(..., h + 2R, w + 2R) -> a view (..., S, S, h, w), S = 2R + 1: element [..., a, b, y, x] is
    x[..., y + a, x + b], the pixel at offset (a - R, b - R) of pixel (y, x)."""
    side = 2 * window_radius + 1
    h, w = x.shape[-2] - side + 1, x.shape[-1] - side + 1
    return x.unfold(-2, h, 1).unfold(-2, w, 1)


def box_sum(x: torch.Tensor, radius: int) -> torch.Tensor:
    """Sums over (2r + 1)^2 boxes, no padding: (..., h + 2r, w + 2r) -> (..., h, w); each sum is
    taken directly over its 2r + 1 terms per axis (no running sums: no cancellation)."""
    if radius == 0:
        return x
    n = 2 * radius + 1
    return x.unfold(-2, n, 1).sum(-1).unfold(-1, n, 1).sum(-1)
