import numpy as np
import pytest
from skimage.metrics import peak_signal_noise_ratio, structural_similarity

from pipeline.evaluate.metrics import PSNR_CAP_DB, mape, psnr, relmse, ssim
from pipeline.evaluate.tonemap import metric_tonemap, to_srgb8


@pytest.fixture
def pair() -> tuple[np.ndarray, np.ndarray]:
    rng = np.random.default_rng(3)
    y = (rng.random((37, 29, 3)) * 1.6).astype(np.float32)  # HDR: some values above 1 get clipped
    x = (y + rng.normal(0, 0.2, y.shape)).astype(np.float32)
    return x, y


def test_relmse_and_mape_hand_computed():
    y = np.array([[[0.0, 1.0, 2.0]]], dtype=np.float32)
    x = np.array([[[0.1, 1.0, 1.0]]], dtype=np.float32)
    assert relmse(x, y) == pytest.approx((0.01 / 0.01 + 0.0 + 1.0 / 4.01) / 3)
    assert mape(x, y) == pytest.approx((0.1 / 0.01 + 0.0 + 1.0 / 2.01) / 3)
    assert relmse(y, y) == 0.0 and mape(y, y) == 0.0


def test_ssim_matches_skimage(pair):
    x, y = pair
    expected = structural_similarity(
        metric_tonemap(x), metric_tonemap(y),
        gaussian_weights=True, sigma=1.5, use_sample_covariance=False, data_range=1, channel_axis=-1,
    )
    assert ssim(x, y) == pytest.approx(expected, abs=1e-10)
    assert ssim(y, y) == pytest.approx(1.0)


def test_psnr_matches_skimage_and_is_capped(pair):
    x, y = pair
    expected = peak_signal_noise_ratio(metric_tonemap(y), metric_tonemap(x), data_range=1)
    assert psnr(x, y) == pytest.approx(expected, abs=1e-10)
    assert psnr(y, y) == PSNR_CAP_DB


def test_metrics_reject_bad_shapes(pair):
    x, y = pair
    with pytest.raises(ValueError):
        relmse(x, y[:-1])
    with pytest.raises(ValueError):
        ssim(x[:10], y[:10])


def test_to_srgb8_clamps_encodes_and_marks_nonfinite():
    img = np.array([[[0.0, 0.5, 1.0], [2.0, -1.0, 0.002], [np.nan, 0.5, 0.5], [np.inf, 0, 0]]], np.float32)
    out = to_srgb8(img)
    assert out.dtype == np.uint8 and out.shape == (1, 4, 3)
    assert out[0, 0].tolist() == [0, 188, 255]  # sRGB(0.5) = 0.7354
    assert out[0, 1].tolist() == [255, 0, round(255 * 12.92 * 0.002)]
    assert out[0, 2].tolist() == out[0, 3].tolist() == [255, 0, 255]
    assert to_srgb8(img, exposure=2.0)[0, 0].tolist() == [0, 255, 255]
