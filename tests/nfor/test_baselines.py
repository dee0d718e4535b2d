"""The Gaussian baseline: a normalised, truncated Gaussian over the image axes, edges replicated."""
import math

import numpy as np
import pytest

from pipeline.nfor.baselines import gaussian_denoise


@pytest.mark.parametrize("sigma", [0.6, 1.0, 1.5])
def test_impulse_response_is_the_truncated_normalised_gaussian_per_channel(sigma):
    radius = math.ceil(3 * sigma)
    img = np.zeros((17, 19, 3), dtype=np.float32)
    img[8, 9, 1] = 1.0
    out = gaussian_denoise(img, sigma)
    taps = np.exp(-np.arange(-radius, radius + 1) ** 2 / (2 * sigma * sigma))
    taps /= taps.sum()
    expect = np.zeros((17, 19))
    expect[8 - radius:9 + radius, 9 - radius:10 + radius] = np.outer(taps, taps)
    assert out.dtype == np.float32 and out.shape == img.shape
    np.testing.assert_allclose(out[..., 1], expect, atol=1e-6)
    assert not out[..., 0].any() and not out[..., 2].any()  # channels are not mixed


def test_edges_are_replicated_so_a_ramp_stays_flat_across_the_border():
    img = np.broadcast_to(np.linspace(0.1, 0.9, 12, dtype=np.float32)[None, :, None], (10, 12, 3)).copy()
    out = gaussian_denoise(img, 1.0)
    np.testing.assert_allclose(out[0], out[5], atol=1e-6)  # rows are unchanged by the vertical pass
    assert out[0, 0, 0] > img[0, 0, 0] and out[0, -1, 0] < img[0, -1, 0]  # replicated, not zero-padded
