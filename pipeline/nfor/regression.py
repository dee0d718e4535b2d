"""Collaborative first-order regression (NFOR §5.2): per pixel, a weighted least-squares fit of
the colour over its (2R + 1)^2 window on [1, dx, dy, f - f(centre)], reconstructed at every
window pixel and averaged with the same weights over all the windows covering a pixel."""
from __future__ import annotations

from collections.abc import Sequence

import torch
import torch.nn.functional as tf

from pipeline.nfor.nlmeans import nlmeans_weights
from pipeline.nfor.solve import SolveStats, solve_normal_equations
from pipeline.nfor.tiles import pad, replicate_pad, tiles, window_size


def _window_index(n: int, h: int, w: int, window_radius: int, device: torch.device) -> torch.Tensor:
    """(N h w, K) row indices into N stacked, flattened (h + 2R) x (w + 2R) blocks: every block
    pixel's window, offsets in ``tiles.window_size`` order."""
    r, stride = window_radius, w + 2 * window_radius
    ys, xs = torch.meshgrid(torch.arange(h, device=device), torch.arange(w, device=device), indexing="ij")
    centre = ((ys + r) * stride + xs + r).reshape(1, -1, 1) + \
        torch.arange(n, device=device).reshape(-1, 1, 1) * (h + 2 * r) * stride
    dy, dx = torch.meshgrid(torch.arange(-r, r + 1, device=device), torch.arange(-r, r + 1, device=device),
                            indexing="ij")
    return (centre + (dy * stride + dx).reshape(1, 1, -1)).reshape(n * h * w, -1)


def _design(features: torch.Tensor, index: torch.Tensor) -> torch.Tensor:
    """Design matrices (N h w, K, D + 3) of a block, rows [1, dx, dy, f(q) - f(p)], from the
    block's features with their window halo (N, D, h + 2R, w + 2R)."""
    n, _, h, w = features.shape
    ys, xs = torch.meshgrid(torch.arange(h, dtype=features.dtype, device=features.device),
                            torch.arange(w, dtype=features.dtype, device=features.device), indexing="ij")
    coords = torch.stack([torch.ones_like(xs), xs, ys]).expand(n, 3, h, w)
    rows = torch.cat([coords, features], dim=1).permute(0, 2, 3, 1).reshape(n * h * w, -1)
    centre = torch.index_select(rows, 0, index[:, index.shape[1] // 2])
    centre[:, 0] = 0.0  # the intercept column stays 1
    design = torch.index_select(rows, 0, index.flatten()).view(*index.shape, rows.shape[1])
    return design.sub_(centre.unsqueeze(1))


def _rows(x: torch.Tensor, index: torch.Tensor) -> torch.Tensor:
    """Block values (N, C, h + 2R, w + 2R) at every window pixel: (N h w, K, C)."""
    flat = x.permute(0, 2, 3, 1).reshape(-1, x.shape[1])
    return torch.index_select(flat, 0, index.flatten()).view(*index.shape, x.shape[1])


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
    side, big_k = 2 * r + 1, window_size(r)
    g, v = replicate_pad(guide, halo), replicate_pad(guide_var, halo)
    m = pad(torch.ones_like(guide[:1, :1]), halo)
    x, feats = pad(image, r), pad(features, r)
    shape = (n, c + 1, height + 2 * r, width + 2 * r)
    accs = [torch.zeros(shape, dtype=image.dtype, device=image.device) for _ in bandwidths]
    stats = SolveStats()
    for y0, y1, x0, x1 in tiles(height, width, tile):
        h, w = y1 - y0, x1 - x0
        region = (..., slice(y0, y1 + 2 * halo), slice(x0, x1 + 2 * halo))
        window = (..., slice(y0, y1 + 2 * r), slice(x0, x1 + 2 * r))
        index = _window_index(n, h, w, r, image.device)  # (N L, K)
        design, target = _design(feats[window], index), _rows(x[window], index)
        all_weights = nlmeans_weights(g[region], v[region], m[region], r, patch_radius, bandwidths, joint=True)
        for acc, weights in zip(accs, all_weights):
            wts = weights.reshape(n, big_k, h * w).transpose(1, 2).reshape(n * h * w, big_k, 1)
            weighted_t = (design * wts).transpose(1, 2)
            beta, s = solve_normal_equations(weighted_t @ design, weighted_t @ target, ridge)
            stats += s
            fitted = torch.cat([design @ beta, torch.ones_like(wts)], dim=2).mul_(wts)  # [w X beta, w]
            cols = fitted.view(n, h * w, big_k, c + 1).permute(0, 3, 2, 1).reshape(n, (c + 1) * big_k, h * w)
            acc[window] += tf.fold(cols, (h + 2 * r, w + 2 * r), side)
    core = (..., slice(r, r + height), slice(r, r + width))
    return [acc[core][:, :c] / acc[core][:, c:] for acc in accs], stats
