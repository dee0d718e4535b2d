"""Tiling and windows: blocks of output pixels, padded inputs, and every pixel's window of
neighbours."""
from __future__ import annotations

from collections.abc import Iterator

import torch
import torch.nn.functional as tf


def tiles(height: int, width: int, tile: int) -> Iterator[tuple[int, int, int, int]]:
    """(y0, y1, x0, x1) blocks of at most ``tile`` x ``tile`` pixels covering the image."""
    for y0 in range(0, height, tile):
        for x0 in range(0, width, tile):
            yield y0, min(height, y0 + tile), x0, min(width, x0 + tile)


def pad(x: torch.Tensor, halo: int) -> torch.Tensor:
    """(N, C, H, W) -> (N, C, H + 2 halo, W + 2 halo), zeros outside the image."""
    return tf.pad(x, (halo, halo, halo, halo))


def window_size(window_radius: int) -> int:
    """Number of offsets K in a (2R + 1)^2 window; offset (dy, dx) has index
    (dy + R) (2R + 1) + (dx + R), so the centre is K // 2."""
    return (2 * window_radius + 1) ** 2


def neighbours(x: torch.Tensor, window_radius: int) -> torch.Tensor:
    """(N, C, h + 2R, w + 2R) -> (N, C, K, h, w): x at every window offset of every pixel."""
    n, c, hp, wp = x.shape
    side = 2 * window_radius + 1
    return tf.unfold(x, side).view(n, c, side * side, hp - side + 1, wp - side + 1)


def replicate_pad(x: torch.Tensor, halo: int) -> torch.Tensor:
    """(N, C, H, W) -> (N, C, H + 2 halo, W + 2 halo), edge pixels repeated outside the image."""
    return tf.pad(x, (halo, halo, halo, halo), mode="replicate")
