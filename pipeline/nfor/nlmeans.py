"""NL-means weights with the Rousselle et al. (2012) variance-cancelling patch distance, and the
NL-means filter built on them. Tensors are (N, C, H, W) float32; variances are of the guide's
per-pixel estimate, in the guide's units squared."""
from __future__ import annotations

from collections.abc import Sequence

import torch
import torch.nn.functional as tf

from pipeline.nfor.params import NlMeansParams
from pipeline.nfor.tiles import neighbours, pad, replicate_pad, tiles

EPSILON = 1e-7  # keeps the distance finite where both variances are 0
DISTANCE_CLAMP = 1e4  # per-pixel squared distances are clamped to this before patch averaging
MIN_CENTER_WEIGHT = 1e-4  # every pixel keeps at least this weight on itself: sums never vanish


def _box_sum_1d(x: torch.Tensor, radius: int, dim: int) -> torch.Tensor:
    """Sums over windows of 2r + 1 along ``dim`` (no padding: that size shrinks by 2r), from a
    running sum; float32 rounding is that of the running sum (< 1e-6 of a row's total)."""
    n = 2 * radius + 1
    s = x.cumsum(dim)
    out = s.narrow(dim, n - 1, s.shape[dim] - n + 1).clone()
    out.narrow(dim, 1, out.shape[dim] - 1).sub_(s.narrow(dim, 0, s.shape[dim] - n))
    return out


def _box_sum(x: torch.Tensor, radius: int) -> torch.Tensor:
    """Sums over (2r + 1)^2 boxes, no padding: (..., h + 2r, w + 2r) -> (..., h, w)."""
    if radius == 0:
        return x
    return _box_sum_1d(_box_sum_1d(x, radius, -2), radius, -1)


#: Offsets of the window are processed a few rows at a time so that the temporaries of one
#: chunk (about this many floats each) stay in cache.
CHUNK_FLOATS = 1 << 18


def _row_neighbours(x: torch.Tensor, window_radius: int, dy0: int, dy1: int, inner: tuple[int, int]) -> torch.Tensor:
    """(N, C, ih + 2R, iw + 2R) -> (N, C, (dy1 - dy0)(2R + 1), ih, iw): x at the window offsets of
    rows dy0..dy1-1 (0-based window rows) of every pixel of the (ih, iw) interior."""
    n, c = x.shape[:2]
    rows, side = dy1 - dy0, 2 * window_radius + 1
    patch = tf.unfold(x[..., dy0:dy0 + rows - 1 + inner[0], :], (rows, side))
    return patch.view(n, c, rows * side, *inner)


def nlmeans_weights(guide: torch.Tensor, var: torch.Tensor, valid: torch.Tensor, window_radius: int,
                    patch_radius: int, ks: Sequence[float], joint: bool = False) -> list[torch.Tensor]:
    """NL-means weights between every pixel p of a block and every q = p + offset of its window,
    one tensor per bandwidth in ``ks``. ``guide``, ``var``: (N, C, h + 2H, w + 2H), the block
    with a halo H = R + F (outside the image: edge-replicated); ``valid``: (1, 1, same), 1 on
    image pixels. Returns (N, K, C, h, w) per k, or with ``joint`` (N, K, 1, h, w), the minimum
    over the channels' weights.

    Per pixel pair d^2 = [(g_p - g_q)^2 - (v_p + min(v_p, v_q))] / (k^2 (v_p + v_q + eps)),
    clamped to <= 1e4 and averaged over the (2F + 1)^2 patch; w = exp(-max(d^2, 0)), 0 where q
    lies outside the image; the centre weight is at least 1e-4. (The reference implementation
    adds eps after scaling by k^2; the two differ only where both variances are below ~1e-7.)"""
    r, f = window_radius, patch_radius
    n, c, hp, wp = guide.shape
    inner = (hp - 2 * r, wp - 2 * r)  # the block plus its patch halo
    h, w = inner[0] - 2 * f, inner[1] - 2 * f
    side = 2 * r + 1
    gp = guide[..., r:hp - r, r:wp - r].unsqueeze(2)
    vp = var[..., r:hp - r, r:wp - r].unsqueeze(2)
    q_valid = neighbours(valid[..., f:hp - f, f:wp - f], r)  # (1, 1, K, h, w)
    out = [torch.empty(n, side * side, 1 if joint else c, h, w, dtype=guide.dtype, device=guide.device) for _ in ks]
    rows = max(1, min(side, CHUNK_FLOATS // (n * c * side * inner[0] * inner[1])))
    for dy0 in range(0, side, rows):
        dy1 = min(side, dy0 + rows)
        vq = _row_neighbours(var, r, dy0, dy1, inner)
        num = (gp - _row_neighbours(guide, r, dy0, dy1, inner)).square_().sub_(torch.minimum(vp, vq).add_(vp))
        dist = num.div_(vq.add_(vp).add_(EPSILON))  # distance at k = 1
        for weights, k in zip(out, ks):
            mean = _box_sum(dist.clamp(max=DISTANCE_CLAMP * k * k), f)  # patch sum of k^2 d^2
            if joint:
                mean = mean.amax(dim=1, keepdim=True)
            scale = -1.0 / (k * k * (2 * f + 1) ** 2)
            weights[:, dy0 * side:dy1 * side] = mean.clamp_(min=0.0).mul_(scale).exp_().transpose(1, 2)
    centre = side * side // 2
    for weights in out:
        weights.mul_(q_valid.transpose(1, 2))
        weights[:, centre].clamp_(min=MIN_CENTER_WEIGHT)
    return out


def nlmeans_filter(image: torch.Tensor, guide: torch.Tensor, var: torch.Tensor, params: NlMeansParams,
                   tile: int, joint: bool = False) -> torch.Tensor:
    """NL-means filter of ``image`` (N, M C, H, W): M images of C channels, each channel c filtered
    with the weights of guide channel c (``guide``/``var``: (N, C, H, W)), or, with ``joint``,
    all with the minimum over the guide channels' weights. Returns (N, M C, H, W); blocks of
    ``tile`` pixels bound the memory."""
    r, f = params.window_radius, params.patch_radius
    halo = r + f
    n, channels, height, width = image.shape
    groups = channels // guide.shape[1]
    if groups * guide.shape[1] != channels:
        raise ValueError(f"image has {channels} channels, not a multiple of the guide's {guide.shape[1]}")
    g, v = replicate_pad(guide, halo), replicate_pad(var, halo)
    m = pad(torch.ones_like(guide[:1, :1]), halo)
    x = pad(image, r)
    out = torch.empty_like(image)
    for y0, y1, x0, x1 in tiles(height, width, tile):
        region = (..., slice(y0, y1 + 2 * halo), slice(x0, x1 + 2 * halo))
        (w,) = nlmeans_weights(g[region], v[region], m[region], r, f, (params.k,), joint)
        w = w.transpose(1, 2).unsqueeze(1)  # (N, 1, C or 1, K, h, w)
        xq = neighbours(x[..., y0:y1 + 2 * r, x0:x1 + 2 * r], r)
        xq = xq.view(n, groups, channels // groups, *xq.shape[2:])
        filtered = (w * xq).sum(dim=3) / w.sum(dim=3)
        out[..., y0:y1, x0:x1] = filtered.reshape(n, channels, y1 - y0, x1 - x0)
    return out
