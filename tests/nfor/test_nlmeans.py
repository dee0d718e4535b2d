"""NL-means weights (Rousselle distance) against a per-pixel loop, and the NL-means filter."""
import numpy as np
import pytest
import torch

import pipeline.nfor.nlmeans as nlmeans
from pipeline.nfor.nlmeans import (
    DISTANCE_CLAMP,
    DISTANCE_CUTOFF,
    EPSILON,
    MIN_CENTER_WEIGHT,
    nlmeans_filter,
    nlmeans_weights,
)
from pipeline.nfor.params import NlMeansParams
from pipeline.nfor.tiles import pad, replicate_pad


def _loop_weights(g: np.ndarray, v: np.ndarray, r: int, f: int, k: float) -> np.ndarray:
    """(C, H, W) -> (K, C, H, W) by definition: patch pixels clamped to the image (replicate)."""
    c, h, w = g.shape
    out = np.zeros(((2 * r + 1) ** 2, c, h, w))
    for y in range(h):
        for x in range(w):
            for j, (dy, dx) in enumerate((dy, dx) for dy in range(-r, r + 1) for dx in range(-r, r + 1)):
                if not (0 <= y + dy < h and 0 <= x + dx < w):
                    continue
                d = np.zeros(c)
                for uy in range(-f, f + 1):
                    for ux in range(-f, f + 1):
                        py, px = np.clip(y + uy, 0, h - 1), np.clip(x + ux, 0, w - 1)
                        qy, qx = np.clip(y + dy + uy, 0, h - 1), np.clip(x + dx + ux, 0, w - 1)
                        vp, vq = v[:, py, px], v[:, qy, qx]
                        num = (g[:, py, px] - g[:, qy, qx]) ** 2 - (vp + np.minimum(vp, vq))
                        d += np.minimum(num / (vp + vq + EPSILON), DISTANCE_CLAMP)
                mean = d / ((2 * f + 1) ** 2 * k * k)
                wgt = np.where(mean > DISTANCE_CUTOFF, 0.0, np.exp(-np.maximum(mean, 0.0)))
                out[j, :, y, x] = np.maximum(wgt, MIN_CENTER_WEIGHT) if dy == dx == 0 else wgt
    return out


def _weights(g: np.ndarray, v: np.ndarray, r: int, f: int, ks, joint=False):
    gt, vt = torch.from_numpy(g)[None].float(), torch.from_numpy(v)[None].float()
    valid = pad(torch.ones(1, 1, *g.shape[1:]), r + f)
    return nlmeans_weights(replicate_pad(gt, r + f), replicate_pad(vt, r + f), valid, r, f, ks, joint)


def test_weights_match_the_definition_inside_and_at_the_border():
    rng = np.random.default_rng(0)
    g = rng.random((2, 6, 7))
    v = rng.random((2, 6, 7)) * 0.05
    v[0, 2, 3] = 0.0  # a noise-free pixel: the epsilon path
    expect = _loop_weights(g, v, r=2, f=1, k=0.7)
    (got,) = _weights(g, v, 2, 1, (0.7,))
    np.testing.assert_allclose(got[0].numpy(), expect, rtol=2e-4, atol=1e-6)


def test_joint_weights_are_the_channel_minimum_and_bandwidths_share_one_call():
    rng = np.random.default_rng(1)
    g, v = rng.random((3, 8, 8)), np.full((3, 8, 8), 0.01)
    per_channel = _weights(g, v, 3, 1, (0.5, 1.0))
    joint = _weights(g, v, 3, 1, (0.5, 1.0), joint=True)
    for pc, j in zip(per_channel, joint):
        np.testing.assert_allclose(j[:, :, 0].numpy(), pc.amin(dim=2).numpy(), rtol=1e-5, atol=1e-7)
    assert (joint[1] >= joint[0] - 1e-6).all()  # a wider bandwidth never weighs a neighbour less


def test_identical_patches_weigh_one_and_outside_neighbours_zero():
    g, v = np.full((1, 5, 5), 0.3), np.full((1, 5, 5), 0.02)
    (w,) = _weights(g, v, 2, 1, (0.5,))
    w = w[0, :, 0]  # (K, H, W)
    assert torch.allclose(w[:, 2, 2], torch.ones(25))  # every neighbour of the centre is inside
    assert w[0, 0, 0] == 0.0 and w[24, 4, 4] == 0.0  # offsets (-2, -2) and (2, 2) leave the image


def test_filter_keeps_a_constant_and_removes_noise_without_crossing_an_edge():
    rng = np.random.default_rng(2)
    truth = np.where(np.arange(32)[None, :] < 16, 0.2, 0.8) * np.ones((32, 1))
    noisy = truth + rng.normal(0, 0.05, truth.shape)
    img = torch.from_numpy(noisy)[None, None].float()
    out = nlmeans_filter(img, img, torch.full_like(img, 0.05 ** 2), NlMeansParams(3, 5, 0.5), tile=16)[0, 0].numpy()
    assert np.mean((out - truth) ** 2) < 0.2 * np.mean((noisy - truth) ** 2)
    assert abs(out[:, 15].mean() - 0.2) < 0.02 and abs(out[:, 16].mean() - 0.8) < 0.02
    const = torch.full((1, 3, 9, 9), 0.7)
    np.testing.assert_allclose(nlmeans_filter(const, const, torch.zeros_like(const), NlMeansParams(1, 3, 1.0), 4),
                               const, rtol=1e-6)


@pytest.mark.parametrize("joint", [False, True])
def test_filter_does_not_depend_on_the_tile_size(joint):
    rng = np.random.default_rng(3)
    img = torch.from_numpy(rng.random((2, 6, 21, 17))).float()  # two groups of the guide's 3 channels
    guide = torch.from_numpy(rng.random((2, 3, 21, 17))).float()
    var = torch.full_like(guide, 0.01)
    p = NlMeansParams(2, 4, 0.5)
    np.testing.assert_allclose(nlmeans_filter(img, guide, var, p, 5, joint),
                               nlmeans_filter(img, guide, var, p, 64, joint),
                               rtol=1e-5, atol=1e-6)


def test_far_patches_weigh_exactly_zero_and_no_weight_is_denormal():
    g = np.zeros((1, 12, 12))
    g[:, :, 6:] = 1.0  # an edge of 1 against a variance of 1e-4: distances of ~5000
    v = np.full((1, 12, 12), 1e-4)
    v[:, 3:5] = 0.02  # and some rows where the distance is moderate
    for k in (0.5, 1.0):
        (w,) = _weights(g, v, 3, 1, (k,))
        expect = _loop_weights(g, v, 3, 1, k)
        np.testing.assert_allclose(w[0].numpy(), expect, rtol=2e-4, atol=1e-6)
        assert w[0, 3 * 7 + 4, 0, 6, 5] == 0.0  # q = p + (0, 1) lies across the edge, inside the image
        assert float(w[w != 0].min()) >= np.exp(-DISTANCE_CUTOFF - 1)


@pytest.mark.parametrize("joint", [False, True])
def test_chunks_of_window_offsets_and_channels_do_not_change_the_result(joint, monkeypatch):
    rng = np.random.default_rng(4)
    g, v = rng.random((4, 11, 9)), rng.random((4, 11, 9)) * 0.05
    img = torch.from_numpy(rng.random((1, 8, 11, 9))).float()
    guide, var = torch.from_numpy(g)[None].float(), torch.from_numpy(v)[None].float()
    p = NlMeansParams(2, 3, 0.7)
    whole = _weights(g, v, 3, 2, (0.5, 1.0), joint), nlmeans_filter(img, guide, var, p, 64, joint)
    monkeypatch.setattr(nlmeans, "CHUNK_FLOATS", 1)  # one row of offsets and one channel at a time
    chunked = _weights(g, v, 3, 2, (0.5, 1.0), joint), nlmeans_filter(img, guide, var, p, 64, joint)
    for a, b in zip(whole[0], chunked[0]):
        torch.testing.assert_close(a, b, rtol=0, atol=0)
    torch.testing.assert_close(whole[1], chunked[1], rtol=1e-6, atol=1e-7)
