"""Collaborative regression: exact on affine signals, equal to a per-pixel loop, tile independent."""
import numpy as np
import pytest
import torch

import pipeline.nfor.regression as regression
from pipeline.nfor.nlmeans import nlmeans_weights
from pipeline.nfor.regression import collaborative_regression
from pipeline.nfor.tiles import pad, replicate_pad


def _inputs(seed: int, h: int, w: int, d: int = 2):
    rng = np.random.default_rng(seed)
    t = lambda a: torch.from_numpy(a).float()[None]  # noqa: E731
    return t(rng.random((3, h, w))), t(rng.random((3, h, w))), t(rng.random((3, h, w)) * 0.02), t(rng.random((d, h, w)))


def test_affine_colour_in_position_and_features_is_reproduced_exactly():
    _, guide, var, feats = _inputs(0, 14, 15)
    yy, xx = torch.meshgrid(torch.arange(14.0), torch.arange(15.0), indexing="ij")
    image = torch.stack([0.1 + 0.01 * xx + 0.5 * feats[0, 0], 0.3 - 0.02 * yy + 0.2 * feats[0, 1],
                         0.2 + feats[0, 0] - feats[0, 1]])[None]
    (out,), stats = collaborative_regression(image, guide, var, feats, 1, 3, (1.0,), 0.0, 8)
    torch.testing.assert_close(out, image, rtol=1e-4, atol=1e-4)
    assert stats.windows == 14 * 15 and stats.fallbacks == 0


def test_matches_a_per_pixel_weighted_least_squares_loop():
    image, guide, var, feats = _inputs(1, 7, 8)
    r, f, k = 2, 1, 0.8
    (w,) = nlmeans_weights(replicate_pad(guide, r + f), replicate_pad(var, r + f), pad(torch.ones(1, 1, 7, 8), r + f),
                           r, f, (k,), joint=True)
    w = w[0, :, 0].double().numpy()  # (K, H, W)
    img, fe = image[0].double().numpy(), feats[0].double().numpy()
    acc, tot = np.zeros((3, 7, 8)), np.zeros((7, 8))
    offsets = [(dy, dx) for dy in range(-r, r + 1) for dx in range(-r, r + 1)]
    for y in range(7):
        for x in range(8):
            qs = [(j, y + dy, x + dx, dy, dx) for j, (dy, dx) in enumerate(offsets)
                  if 0 <= y + dy < 7 and 0 <= x + dx < 8]
            design = np.array([[1.0, dx, dy, *(fe[:, qy, qx] - fe[:, y, x])] for _, qy, qx, dy, dx in qs])
            wq = np.array([w[j, y, x] for j, *_ in qs])
            targets = np.array([img[:, qy, qx] for _, qy, qx, _, _ in qs])
            sw = np.sqrt(wq)[:, None]
            beta = np.linalg.lstsq(design * sw, targets * sw, rcond=None)[0]
            for (_, qy, qx, _, _), row, wj in zip(qs, design @ beta, wq):
                acc[:, qy, qx] += wj * row
                tot[qy, qx] += wj
    (out,), _ = collaborative_regression(image, guide, var, feats, f, r, (k,), 0.0, 4)
    np.testing.assert_allclose(out[0].numpy(), acc / tot, rtol=1e-3, atol=1e-4)


def test_bandwidths_share_one_call_and_tiles_do_not_change_the_result():
    image, guide, var, feats = _inputs(2, 19, 13, d=3)
    together, _ = collaborative_regression(image, guide, var, feats, 3, 4, (0.5, 1.0), 1e-4, 64)
    for k, expect in zip((0.5, 1.0), together):
        (alone,), _ = collaborative_regression(image, guide, var, feats, 3, 4, (k,), 1e-4, 6)
        torch.testing.assert_close(alone, expect, rtol=1e-4, atol=1e-5)


@pytest.mark.parametrize("rows", [1, 4])
def test_batches_of_pixel_rows_do_not_change_the_result(rows, monkeypatch):
    rng = np.random.default_rng(3)
    t = lambda a: torch.from_numpy(a).float()  # noqa: E731
    image, guide, var, feats = t(rng.random((2, 3, 11, 9))), t(rng.random((2, 3, 11, 9))), \
        t(rng.random((2, 3, 11, 9)) * 0.02), t(rng.random((2, 2, 11, 9)))  # N = 2 halves, D = 2
    whole, s_whole = collaborative_regression(image, guide, var, feats, 2, 3, (0.5, 1.0), 1e-4, 64)
    # a batch of `rows` pixel rows: N w K (d + C) floats each; 11 rows = 4 + 4 + 3
    monkeypatch.setattr(regression, "BATCH_FLOATS", rows * 2 * 9 * 49 * 8)
    batched, s_batched = collaborative_regression(image, guide, var, feats, 2, 3, (0.5, 1.0), 1e-4, 64)
    for a, b in zip(whole, batched):
        torch.testing.assert_close(a, b, rtol=1e-5, atol=1e-6)
    assert s_whole == s_batched and s_whole.windows == 2 * 2 * 11 * 9
