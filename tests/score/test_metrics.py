import numpy as np
import pytest
from skimage.metrics import peak_signal_noise_ratio, structural_similarity

from pipeline.core.tonemap import metric_tonemap, to_srgb8
from pipeline.score.metrics import PSNR_CAP_DB, flip, flip_map, mape, mse, psnr, relmse, ssim, trimmed_mean
from schemas.run import FlipConfig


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


def test_trimmed_mean_matches_scipy():
    from scipy.stats import trim_mean

    rng = np.random.default_rng(0)
    values = rng.standard_cauchy(1001)
    for trim in (0.0, 0.001, 0.01, 0.1, 0.3):
        assert trimmed_mean(values, trim) == pytest.approx(trim_mean(values, trim), rel=1e-12)
    with pytest.raises(ValueError):
        trimmed_mean(values, 0.5)


def test_trim_drops_per_pixel_outliers(pair):
    x, y = pair
    spiky = x.copy()
    spiky[3, 4] = 1e6  # one firefly pixel
    assert relmse(spiky, y) > 1e3 * relmse(x, y)
    n = y.shape[0] * y.shape[1]
    assert relmse(spiky, y, trim=2 / n) < 1.1 * relmse(x, y)
    # untrimmed, the per-pixel reduction is the plain mean over pixels and channels
    assert relmse(x, y) == pytest.approx(np.mean((x.astype(float) - y) ** 2 / (y.astype(float) ** 2 + 0.01)))
    assert mse(x, y) == pytest.approx(np.mean((x.astype(float) - y) ** 2))
    assert mse(y, y) == 0.0


def test_ssim_and_psnr_trimmed_against_independent_computation(pair):
    from scipy.stats import trim_mean

    x, y = pair
    _, full = structural_similarity(metric_tonemap(x), metric_tonemap(y), gaussian_weights=True, sigma=1.5,
                                    use_sample_covariance=False, data_range=1, channel_axis=-1, full=True)
    per_pixel = full[5:-5, 5:-5].mean(axis=-1)
    assert ssim(x, y, trim=0.05) == pytest.approx(trim_mean(per_pixel.ravel(), 0.05), abs=1e-10)
    sq = ((metric_tonemap(x) - metric_tonemap(y)) ** 2).mean(axis=-1)
    assert psnr(x, y, trim=0.05) == pytest.approx(10 * np.log10(1 / trim_mean(sq.ravel(), 0.05)), abs=1e-10)


def _aces(x: np.ndarray) -> np.ndarray:
    """FLIP's ACES fit (Narkowicz 2015 with FLIP's 0.6 pre-scale), clamped to [0, 1]."""
    a, b, c, d, e, f = 0.6 * 0.6 * 2.51, 0.6 * 0.03, 0.0, 0.6 * 0.6 * 2.43, 0.6 * 0.59, 0.14
    return np.clip((x * (a * x + b) + c) / (x * (d * x + e) + f), 0.0, 1.0)


def test_flip_is_zero_on_identical_images_and_matches_ldr_flip_per_exposure():
    import flip_evaluator

    rng = np.random.default_rng(5)
    y = (rng.random((40, 48, 3)) ** 3 * 6).astype(np.float32)  # HDR, up to 6
    x = np.clip(y + rng.normal(0, 0.3, y.shape), 0, None).astype(np.float32)
    cfg = FlipConfig(start_exposure=-2.0, stop_exposure=2.0, exposures=5)
    assert flip(y, y, cfg) == 0.0
    # HDR-FLIP = per-pixel max over exposures of LDR-FLIP on the ACES-tone-mapped exposures,
    # rebuilt here from flip's own LDR call
    ldr_max = np.zeros(y.shape[:2])
    for ev in np.linspace(cfg.start_exposure, cfg.stop_exposure, cfg.exposures):
        ref, test = (_aces(img * 2.0**ev).astype(np.float32) for img in (y, x))
        err, _, _ = flip_evaluator.evaluate(ref, test, "LDR", inputsRGB=False, applyMagma=False,
                                            parameters={"ppd": cfg.ppd})
        ldr_max = np.maximum(ldr_max, err.reshape(y.shape[:2]))
    np.testing.assert_allclose(flip_map(x, y, cfg), ldr_max, atol=1e-5)
    assert flip(x, y, cfg) == pytest.approx(ldr_max.mean(), abs=1e-6)
    assert 0.0 < flip(x, y, cfg, trim=0.01) < flip(x, y, cfg)
    with pytest.raises(ValueError, match="finite"):
        flip(np.full_like(x, np.nan), y, cfg)
