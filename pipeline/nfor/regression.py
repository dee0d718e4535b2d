"""Collaborative first-order regression (Bitterli et al. 2016, §5.2): per pixel, a weighted least-squares fit of
the colour over its (2R + 1)^2 window on [1, dx, dy, f - f(centre)], reconstructed at every
window pixel and averaged with the same weights over all the windows covering a pixel.

A block of output pixels gets its NL-means weights at once; its windows are then regressed a few
pixel rows at a time, so that those rows' design matrices (built from strided views of the
padded block, K = (2R + 1)^2 rows of [1, dx, dy, f(q) - f(p), colour(q)] each) stay in cache.
All bandwidths share one design and go through each batched product together."""
from __future__ import annotations

from collections.abc import Sequence

import torch
import torch.nn.functional as tf

from pipeline.nfor.nlmeans import weight_chunks
from pipeline.nfor.solve import SolveStats, solve_normal_equations
from pipeline.nfor.tiles import pad, replicate_pad, tiles, window_view
from pipeline.nfor.workers import map_blocks

#: Pixel rows per batch of windows are chosen so that a batch's design holds about this many floats.
BATCH_FLOATS = 1 << 20


def _block_weights(guide: torch.Tensor, var: torch.Tensor, valid: torch.Tensor, window_radius: int,
                   patch_radius: int, bandwidths: Sequence[float]) -> torch.Tensor:
    """Joint NL-means weights of a block (inputs as in ``nlmeans.nlmeans_weights``) for every
    bandwidth, pixel-major: (N, h, w, B, S, S), S = 2R + 1, element [n, y, x, i, a, b] weighing
    offset (a - R, b - R) of pixel (y, x) at bandwidth i."""
    n, _, hp, wp = guide.shape
    halo = window_radius + patch_radius
    side = 2 * window_radius + 1
    out = torch.empty(n, hp - 2 * halo, wp - 2 * halo, len(bandwidths), side, side, dtype=guide.dtype,
                      device=guide.device)
    for a0, a1, chunk in weight_chunks(guide, var, valid, window_radius, patch_radius, bandwidths, joint=True):
        for i, part in enumerate(chunk):  # (N, 1, rows, S, h, w)
            out[:, :, :, i, a0:a1] = part[:, 0].permute(0, 3, 4, 1, 2)
    return out


def _design_buffer(n: int, rows: int, w: int, window_radius: int, columns: int, like: torch.Tensor) -> torch.Tensor:
    """Transposed designs of a batch of windows, (N, rows, w, columns, S, S): column j of window
    (y, x) at offset (a - R, b - R) is [..., j, a, b]. Columns 0, 1, 2 (1, dx, dy: the same for
    every window) are filled in; the rest is written per batch."""
    r = window_radius
    side = 2 * r + 1
    z = torch.empty(n, rows, w, columns, side, side, dtype=like.dtype, device=like.device)
    offsets = torch.arange(-r, r + 1, dtype=like.dtype, device=like.device)
    z[:, :, :, 0] = 1.0
    z[:, :, :, 1] = offsets  # dx varies along the last window axis
    z[:, :, :, 2] = offsets[:, None]
    return z


def _fit_batch(z: torch.Tensor, weights: torch.Tensor, d: int, ridge: float,
               left: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor, SolveStats]:
    """Weighted least squares of a batch of L windows of K pixels: ``z`` (L, d + c, K) the
    transposed designs (d regressors, then the c targets), ``weights`` (L, B, K) one row per
    bandwidth; ``left``: scratch of at least L B d K floats. Returns the factors
    [beta | e_0]^T (L, B, c + 1, d) and (W X)^T (L, B, d, K) whose product is, per window and
    bandwidth, its weighted reconstruction at every window pixel and the weights themselves
    (column 0 of X is 1), and the solver's counts."""
    big_l, cols, big_k = z.shape
    b = weights.shape[1]
    left = torch.mul(z[:, None, :d], weights[:, :, None], out=left[:big_l * b * d * big_k].view(big_l, b, d, big_k))
    normal = (left.view(big_l, b * d, big_k) @ z.transpose(1, 2)).view(big_l * b, d, cols)  # [X^T W X | X^T W Y]
    beta, stats = solve_normal_equations(normal[..., :d], normal[..., d:], ridge)
    # contiguous, which makes the batched product with (W X)^T several times faster
    coef = torch.zeros(big_l, b, cols - d + 1, d, dtype=beta.dtype, device=beta.device)
    coef[:, :, :-1] = beta.view(big_l, b, d, cols - d).transpose(2, 3)
    coef[:, :, -1, 0] = 1.0
    return coef, left, stats


def _windows_buffer(n: int, rows: int, w: int, nb: int, c1: int, side: int, like: torch.Tensor) -> torch.Tensor:
    """Zeros (N, rows, w + 2 (S - 1), B, C + 1, S S): every window's reconstruction, S - 1 empty
    windows at each end of a row (``_scatter`` reads across them). Only the middle is ever
    written, so one buffer serves every batch of a block."""
    return torch.zeros(n, rows, w + 2 * (side - 1), nb, c1, side * side, dtype=like.dtype, device=like.device)


def _scatter(acc: torch.Tensor, windows: torch.Tensor, side: int) -> None:
    """Adds every window's weighted reconstruction and weights ``windows`` (N, rows, w + 2 (S - 1),
    B, C + 1, S S; ``_windows_buffer``) to ``acc`` (B, N, C + 1, rows + S - 1, w + S - 1) at the
    window pixels (a fold).

    Window x's value at offset (a, b) belongs to column t = x + b: a strided view puts, for each
    t, the windows x = t - b of every b side by side (the empty ones where x leaves the row), so
    one sum adds up each row's contributions; a fold along the rows (kernel S x 1) then adds
    those at y + a."""
    n, rows, wp, nb, c1, _ = windows.shape
    t = wp - side + 1  # = w + S - 1
    st = windows.stride()
    # element [n, i, c, a, y, t, b'] = windows[n, y, t + b', i, c, a S + (S - 1 - b')]
    view = windows.as_strided((n, nb, c1, side, rows, t, side), (st[0], st[3], st[4], side, st[1], st[2], st[2] - 1),
                              windows.storage_offset() + side - 1)
    per_row = view.sum(dim=6).view(n * nb, c1 * side, rows * t)  # (N B, (C + 1) S, rows (w + S - 1))
    out = tf.fold(per_row, acc.shape[-2:], (side, 1)).view(n, nb, c1, *acc.shape[-2:])
    acc += out.transpose(0, 1)


def _regress_block(acc: torch.Tensor, values: torch.Tensor, centre: torch.Tensor, weights: torch.Tensor,
                   ridge: float) -> SolveStats:
    """Regresses every window of a block, a few pixel rows at a time, and adds the results to
    ``acc`` (B, N, C + 1, h + 2R, w + 2R). ``values``: (N, h, w, D + C, S, S) view, the features
    and colour of every window pixel; ``centre``: (N, h, w, D + C, 1, 1), the window centre's
    features and zeros; ``weights``: (N, h, w, B, S, S)."""
    n, h, w, channels, side, _ = values.shape
    nb, c1 = weights.shape[3], acc.shape[2]
    big_k, cols = side * side, channels + 3  # design and targets: [1, dx, dy, features, colour]
    d = cols - c1 + 1
    rows = max(1, min(h, BATCH_FLOATS // (n * w * big_k * cols)))
    z = _design_buffer(n, rows, w, side // 2, cols, values)
    windows = _windows_buffer(n, rows, w, nb, c1, side, values)
    left = torch.empty(n * rows * w * nb * d * big_k, dtype=values.dtype, device=values.device)
    stats = SolveStats()
    for y0 in range(0, h, rows):
        y1 = min(h, y0 + rows)
        zb = z[:, :y1 - y0]
        torch.sub(values[:, y0:y1], centre[:, y0:y1], out=zb[:, :, :, 3:])  # f(q) - f(p), colour(q)
        batch = n * (y1 - y0) * w
        coef, wx, s = _fit_batch(zb.reshape(batch, cols, big_k), weights[:, y0:y1].reshape(batch, nb, big_k), d,
                                 ridge, left)
        stats += s
        coef, wx = coef.view(n, y1 - y0, w * nb, c1, d), wx.view(n, y1 - y0, w * nb, d, big_k)
        for i in range(n):  # one product per pixel row, straight into its place between the empty windows
            for j in range(y1 - y0):
                torch.bmm(coef[i, j], wx[i, j], out=windows[i, j, side - 1:side - 1 + w].view(w * nb, c1, big_k))
        _scatter(acc[..., y0:y1 + side - 1, :], windows[:, :y1 - y0], side)
    return stats


def collaborative_regression(image: torch.Tensor, guide: torch.Tensor, guide_var: torch.Tensor,
                             features: torch.Tensor, patch_radius: int, window_radius: int,
                             bandwidths: Sequence[float], ridge: float,
                             tile: int) -> tuple[list[torch.Tensor], SolveStats]:
    """Regress ``image`` (N, C, H, W) on ``features`` (N, D, H, W) with NL-means weights from
    ``guide``/``guide_var`` (N, Cg, H, W; the minimum over the guide's channels, patch radius F),
    once per bandwidth k in ``bandwidths`` (the design is shared). Each window's normal equations
    (d = D + 3) go to ``solve_normal_equations`` with ``ridge``. Returns the filtered
    (N, C, H, W) per bandwidth and the solver's counts over all of them."""
    r = window_radius
    halo = r + patch_radius
    n, c, height, width = image.shape
    g, v = replicate_pad(guide, halo), replicate_pad(guide_var, halo)
    m = pad(torch.ones_like(guide[:1, :1]), halo)
    # [features, colour] at every window pixel (zero outside the image, where every weight is 0),
    # less the window centre's features: the colour is not centred
    values = window_view(pad(torch.cat([features, image], dim=1), r), r).permute(0, 4, 5, 1, 2, 3)
    centre = torch.cat([features, torch.zeros_like(image)], dim=1).permute(0, 2, 3, 1)[..., None, None]
    acc = torch.zeros(len(bandwidths), n, c + 1, height + 2 * r, width + 2 * r, dtype=image.dtype,
                      device=image.device)

    def regress(block: tuple[int, int, int, int]) -> tuple[tuple[int, int, int, int], torch.Tensor, SolveStats]:
        y0, y1, x0, x1 = block
        region = (..., slice(y0, y1 + 2 * halo), slice(x0, x1 + 2 * halo))
        weights = _block_weights(g[region], v[region], m[region], r, patch_radius, bandwidths)
        part = acc.new_zeros(*acc.shape[:3], y1 - y0 + 2 * r, x1 - x0 + 2 * r)  # blocks overlap by 2R
        return block, part, _regress_block(part, values[:, y0:y1, x0:x1], centre[:, y0:y1, x0:x1], weights, ridge)

    stats = SolveStats()
    for (y0, y1, x0, x1), part, s in map_blocks(regress, tiles(height, width, tile)):
        acc[..., y0:y1 + 2 * r, x0:x1 + 2 * r] += part
        stats += s
    core = (..., slice(r, r + height), slice(r, r + width))
    return [a[core][:, :c] / a[core][:, c:] for a in acc], stats
