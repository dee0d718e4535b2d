"""NFOR's steps one by one: prefilter, bandwidth candidates, MSE estimate, selection, second pass."""
import numpy as np
import torch

from pipeline.nfor.buffers import DEPTH_CHANNEL, to_pair
from pipeline.nfor.params import NforParams
from pipeline.nfor.prefilter import prefilter_features
from pipeline.nfor.second_pass import second_pass
from pipeline.nfor.selection import bandwidth_candidates, blend, mse_estimate, selection_map
from tests.nfor.halves import halves_from, step_edge

CPU = torch.device("cpu")
PARAMS = NforParams(tile=16)


def _pair(a, b):
    return to_pair(a, b, CPU)


def test_depth_is_normalised_by_its_maximum():
    a, b, _ = step_edge(8)
    a["depth"] = a["depth"] * 0 + 4.0
    pair = _pair(a, b)
    assert pair.depth_scale == 4.0
    assert torch.allclose(pair.features[0, DEPTH_CHANNEL], torch.ones(8, 8))
    assert torch.allclose(pair.features[1, DEPTH_CHANNEL], torch.full((8, 8), 0.5))


def test_prefilter_denoises_a_feature_and_keeps_its_edge():
    a, b, truth = step_edge(24)
    rng = np.random.default_rng(5)
    for h in (a, b):  # noisy albedo this time
        h["albedo"] = (truth + rng.normal(0, 0.05, truth.shape)).astype(np.float32)
        h["albedo_var"] = np.full_like(truth, 0.05 ** 2)
    pair = _pair(a, b)
    out = prefilter_features(pair, PARAMS)
    t = torch.from_numpy(truth).permute(2, 0, 1)
    before = (pair.features[:, :3] - t).square().mean()
    assert (out[:, :3] - t).square().mean() < 0.2 * before
    assert float(out[:, :3, :, 12].mean() - out[:, :3, :, 11].mean()) > 0.55  # the 0.6 step stays sharp


def test_prefilter_of_a_half_is_guided_by_the_other_half_only():
    a, b, _ = step_edge(16)
    rng = np.random.default_rng(6)
    noise = [rng.normal(0, 0.05, a["albedo"].shape).astype(np.float32) for _ in range(2)]

    def filtered_a(albedo):  # A's own values change; its weights come from B's features alone
        return prefilter_features(_pair(dict(a, albedo=albedo), b), PARAMS)[0, :3]

    x, y = (filtered_a(a["albedo"] + n) for n in noise)
    both = filtered_a(a["albedo"] + noise[0] + noise[1])
    torch.testing.assert_close(both + filtered_a(a["albedo"]), x + y, rtol=1e-5, atol=1e-6)  # linear in A


def test_both_halves_get_the_average_of_their_variance_estimates():
    a, b, _ = step_edge(8)
    b = dict(b, color_var=b["color_var"] * 3.0)
    pair = _pair(a, b)
    expect = torch.from_numpy(2.0 * a["color_var"]).permute(2, 0, 1)
    for row in pair.color_var:
        torch.testing.assert_close(row, expect)


def test_candidates_wider_bandwidth_smooths_more():
    a, b, truth = step_edge(24, sigma=0.2)
    pair = _pair(a, b)
    (narrow, wide), stats = bandwidth_candidates(pair, prefilter_features(pair, PARAMS), PARAMS)
    assert narrow.shape == wide.shape == (2, 3, 24, 24) and stats.windows == 2 * 2 * 24 * 24
    flat = (..., slice(2, 22), slice(1, 10))  # inside the left half, away from the edge
    assert wide[flat].std() <= narrow[flat].std() + 1e-6
    assert narrow[flat].std() < 0.25 * pair.color[flat].std()


def test_mse_estimate_is_unbiased_for_a_known_bias():
    truth = np.full((48, 48, 3), 0.5, dtype=np.float32)
    a, b = halves_from(truth, truth, sigma=0.1, seed=3)
    pair = _pair(a, b)
    for bias in (0.0, 0.05):
        est = mse_estimate(pair, torch.full_like(pair.color, 0.5 + bias))
        assert est.shape == (1, 3, 48, 48)
        assert abs(float(est.mean()) - bias ** 2) < 1e-3


def test_selection_picks_the_candidate_with_lower_mse():
    a, b, _ = step_edge(20)
    pair = _pair(a, b)
    low, high = torch.zeros(1, 3, 20, 20), torch.ones(1, 3, 20, 20)
    assert torch.allclose(selection_map([high, low], pair, PARAMS), torch.ones(1, 3, 20, 20))
    assert torch.allclose(selection_map([low, high], pair, PARAMS), torch.zeros(1, 3, 20, 20))
    mixed = selection_map([low, torch.rand(1, 3, 20, 20) - 0.5], pair, PARAMS)
    assert ((mixed >= 0) & (mixed <= 1)).all()
    x, y = torch.zeros(2, 3, 20, 20), torch.ones(2, 3, 20, 20)
    assert torch.allclose(blend([x, y], torch.full((1, 3, 20, 20), 0.25)), torch.full((2, 3, 20, 20), 0.25))


def test_second_pass_lowers_the_error_of_noisy_first_pass_halves():
    a, b, truth = step_edge(24)
    pair = _pair(a, b)
    t = torch.from_numpy(truth).permute(2, 0, 1)[None]
    first = t + 0.03 * torch.randn(2, 3, 24, 24, generator=torch.Generator().manual_seed(0))
    out, stats = second_pass(first, pair.features, PARAMS)
    assert out.shape == (1, 3, 24, 24) and stats.windows == 24 * 24
    assert (out - t).square().mean() < 0.3 * (first.mean(0, keepdim=True) - t).square().mean()
