"""NL-means weights with the Rousselle et al. (2012) variance-cancelling patch distance, and the
NL-means filter built on them. Tensors are (N, C, H, W) float32; variances are of the guide's
per-pixel estimate, in the guide's units squared.

Weights are made a few rows of window offsets at a time, as strided views of the padded guide
(no window is copied out), so that every temporary stays in cache."""
from __future__ import annotations

import math
from collections.abc import Iterator, Sequence

import torch
import torch.nn.functional as tf

from pipeline.nfor.params import NlMeansParams
from pipeline.nfor.tiles import box_sum, pad, replicate_pad, tiles, window_view
from pipeline.nfor.workers import map_blocks

EPSILON = 1e-7  # keeps the distance finite where both variances are 0
DISTANCE_CLAMP = 1e4  # per-pixel squared distances (at k = 1) are clamped to this: no inf, no NaN
MIN_CENTER_WEIGHT = 1e-4  # every pixel keeps at least this weight on itself: sums never vanish
#: A patch distance beyond this weighs 0: exp(-40) ~ 4e-18 is far below float32 resolution next
#: to the centre weight, and exp() is slow where its result underflows.
DISTANCE_CUTOFF = 40.0
#: Window offsets are processed a few rows at a time, about this many floats per temporary.
CHUNK_FLOATS = 1 << 19


def _pixel_distances(gp: torch.Tensor, vp: torch.Tensor, vp2: torch.Tensor, gq: torch.Tensor,
                     vq: torch.Tensor) -> torch.Tensor:
    """Per-pixel Rousselle distance at k = 1, [(g_p - g_q)^2 - (v_p + min(v_p, v_q))] /
    (v_p + v_q + eps), clamped to <= DISTANCE_CLAMP: ``gq``/``vq`` (..., S, S, h, w) window views,
    ``gp``/``vp`` and ``vp2`` = 2 v_p broadcast against them. Returns a contiguous tensor."""
    s = torch.add(vq, vp, out=torch.empty(vq.shape, dtype=vq.dtype, device=vq.device))
    d = torch.sub(gq, gp, out=torch.empty_like(s)).square_()
    d.sub_(torch.minimum(s, vp2))  # v_p + min(v_p, v_q) = min(v_p + v_q, 2 v_p)
    return d.div_(s.add_(EPSILON)).clamp_(max=DISTANCE_CLAMP)


def _exp_weights(patch_sum: torch.Tensor, k: float, patch_pixels: int) -> torch.Tensor:
    """exp(-max(d^2, 0)) of the mean distance d^2 = ``patch_sum`` / (k^2 P), and 0 where d^2 is
    beyond DISTANCE_CUTOFF (exp() only sees arguments down to -(cut-off + 1): no underflow)."""
    w = patch_sum.mul(-1.0 / (k * k * patch_pixels)).clamp_(-DISTANCE_CUTOFF - 1.0, 0.0).exp_()
    return tf.threshold_(w, math.exp(-DISTANCE_CUTOFF), 0.0)


def weight_chunks(guide: torch.Tensor, var: torch.Tensor, valid: torch.Tensor, window_radius: int,
                  patch_radius: int, ks: Sequence[float],
                  joint: bool = False) -> Iterator[tuple[int, int, list[torch.Tensor]]]:
    """NL-means weights of a block, window rows a0..a1 - 1 at a time: yields (a0, a1, weights)
    with weights[i] (N, C or 1, a1 - a0, S, h, w) for bandwidth ks[i], S = 2R + 1; element
    [n, c, a - a0, b, y, x] weighs q = p + (a - R, b - R) for p = (y, x). Inputs as in
    ``nlmeans_weights``."""
    r, f = window_radius, patch_radius
    n, c, hp, wp = guide.shape
    side, patch_pixels = 2 * r + 1, (2 * f + 1) ** 2
    gp = guide[..., r:hp - r, r:wp - r][:, :, None, None]  # (N, C, 1, 1, ih, iw), ih = h + 2F
    vp = var[..., r:hp - r, r:wp - r][:, :, None, None]
    vp2 = vp + vp
    gq, vq = window_view(guide, r), window_view(var, r)  # (N, C, S, S, ih, iw)
    inside = valid[..., f:hp - f, f:wp - f]
    q_valid = None if bool(inside.all()) else window_view(inside, r)  # (1, 1, S, S, h, w)
    rows = max(1, min(side, CHUNK_FLOATS // (n * c * side * gp.shape[-2] * gp.shape[-1])))
    for a0 in range(0, side, rows):
        a1 = min(side, a0 + rows)
        patch_sum = box_sum(_pixel_distances(gp, vp, vp2, gq[:, :, a0:a1], vq[:, :, a0:a1]), f)
        if joint:
            patch_sum = patch_sum.amax(dim=1, keepdim=True)
        weights = [_exp_weights(patch_sum, k, patch_pixels) for k in ks]
        for w in weights:
            if q_valid is not None:
                w.mul_(q_valid[:, :, a0:a1])
            if a0 <= r < a1:
                w[:, :, r - a0, r].clamp_(min=MIN_CENTER_WEIGHT)
        yield a0, a1, weights


def nlmeans_weights(guide: torch.Tensor, var: torch.Tensor, valid: torch.Tensor, window_radius: int,
                    patch_radius: int, ks: Sequence[float], joint: bool = False) -> list[torch.Tensor]:
    """NL-means weights between every pixel p of a block and every q = p + offset of its window,
    one tensor per bandwidth in ``ks``. ``guide``, ``var``: (N, C, h + 2H, w + 2H), the block
    with a halo H = R + F (outside the image: edge-replicated); ``valid``: (1, 1, same), 1 on
    image pixels. Returns (N, K, C, h, w) per k, or with ``joint`` (N, K, 1, h, w), the minimum
    over the channels' weights; offset (dy, dx) has index (dy + R) (2R + 1) + (dx + R), so the
    centre is K // 2.

    Per pixel pair d^2 = [(g_p - g_q)^2 - (v_p + min(v_p, v_q))] / (v_p + v_q + eps), clamped
    to <= 1e4, is averaged over the (2F + 1)^2 patch and divided by k^2; w = exp(-max(d^2, 0)),
    0 where q lies outside the image or d^2 > 40; the centre weight is at least 1e-4. (The
    reference implementation adds eps after scaling by k^2, which differs only where both
    variances are below ~1e-7, and clamps at 1e4 k^2, which changes no weight for F <= 3 and
    0.08 <= k <= 2: a patch holding a clamped pixel is past the cut-off either way.)"""
    r, f = window_radius, patch_radius
    n, c, hp, wp = guide.shape
    side, h, w = 2 * r + 1, hp - 2 * (r + f), wp - 2 * (r + f)
    out = [torch.empty(n, side, side, 1 if joint else c, h, w, dtype=guide.dtype, device=guide.device) for _ in ks]
    for a0, a1, chunk in weight_chunks(guide, var, valid, r, f, ks, joint):
        for weights, part in zip(out, chunk):
            weights[:, a0:a1] = part.permute(0, 2, 3, 1, 4, 5)
    return [weights.view(n, side * side, -1, h, w) for weights in out]


def _filter_block(xq: torch.Tensor, guide: torch.Tensor, var: torch.Tensor, valid: torch.Tensor, window_radius: int,
                  patch_radius: int, k: float, joint: bool) -> torch.Tensor:
    """NL-means filtered block (N, M, C, h, w) from its values at every window offset ``xq``
    (N, M, C, S, S, h, w) and the weights of ``guide``/``var``/``valid`` (as in ``nlmeans_weights``)."""
    n, groups, c, _, _, h, w = xq.shape
    num = torch.zeros(n, groups, c, h, w, dtype=xq.dtype, device=xq.device)
    den = torch.zeros(n, 1, 1 if joint else c, h, w, dtype=xq.dtype, device=xq.device)
    for a0, a1, (weights,) in weight_chunks(guide, var, valid, window_radius, patch_radius, (k,), joint):
        weights = weights.unsqueeze(1)  # (N, 1, C or 1, rows, S, h, w)
        num += (weights * xq[:, :, :, a0:a1]).sum(dim=(3, 4))
        den += weights.sum(dim=(3, 4))
    return num / den


def nlmeans_filter(image: torch.Tensor, guide: torch.Tensor, var: torch.Tensor, params: NlMeansParams,
                   tile: int, joint: bool = False) -> torch.Tensor:
    """NL-means filter of ``image`` (N, M C, H, W): M images of C channels, each channel c filtered
    with the weights of guide channel c (``guide``/``var``: (N, C, H, W)), or, with ``joint``,
    all with the minimum over the guide channels' weights. Returns (N, M C, H, W); blocks of
    ``tile`` pixels bound the memory (and go to ``workers.map_blocks``)."""
    r, f = params.window_radius, params.patch_radius
    halo = r + f
    n, channels, height, width = image.shape
    c = guide.shape[1]
    groups = channels // c
    if groups * c != channels:
        raise ValueError(f"image has {channels} channels, not a multiple of the guide's {c}")
    g, v = replicate_pad(guide, halo), replicate_pad(var, halo)
    m = pad(torch.ones_like(guide[:1, :1]), halo)
    x = pad(image, r).view(n, groups, c, height + 2 * r, width + 2 * r)
    out = torch.empty_like(image).view(n, groups, c, height, width)

    def filter_part(job: tuple[tuple[int, int, int, int], slice]) -> None:
        (y0, y1, x0, x1), part = job
        region = (..., slice(y0, y1 + 2 * halo), slice(x0, x1 + 2 * halo))
        xq = window_view(x[..., y0:y1 + 2 * r, x0:x1 + 2 * r], r)  # (N, M, C, S, S, h, w)
        out[:, :, part, y0:y1, x0:x1] = _filter_block(xq[:, :, part], g[region][:, part], v[region][:, part],
                                                      m[region], r, f, params.k, joint)

    jobs = []
    for block in tiles(height, width, tile):
        y0, y1, x0, x1 = block
        # independent channels go a few at a time, so that a row of window offsets fits a chunk
        step = c if joint else max(1, CHUNK_FLOATS // (n * (2 * r + 1) * (y1 - y0 + 2 * f) * (x1 - x0 + 2 * f)))
        jobs += [(block, slice(c0, min(c, c0 + step))) for c0 in range(0, c, step)]
    for _ in map_blocks(filter_part, jobs):
        pass
    return out.view(n, channels, height, width)
