"""The half-buffer relMSE estimator and the doubling rule, on noise models with known answers."""
import numpy as np
import pytest

from pipeline.references.adaptive import EPS, adaptive_spp, estimate_rel_mse

MU = np.random.default_rng(0).uniform(0.0, 2.0, (64, 64, 3))


def _gaussian_halves(sigma_per_sample: float, seed: int):
    """render_halves for colour MU + Gaussian noise of the given per-sample std, fresh each call."""
    rng = np.random.default_rng(seed)

    def render(spp: int):
        s = sigma_per_sample / np.sqrt(spp / 2)
        return MU + rng.normal(0, s, MU.shape), MU + rng.normal(0, s, MU.shape)

    return render


def _true_rel_mse(var_of_mean: np.ndarray) -> float:
    return float(np.mean(var_of_mean / (MU ** 2 + EPS)))


@pytest.mark.parametrize("sigma", [0.05, 0.3])
def test_estimator_matches_the_true_relmse_for_gaussian_noise(sigma):
    a, b = _gaussian_halves(sigma, 1)(2)
    assert estimate_rel_mse(a, b) == pytest.approx(_true_rel_mse(np.full(MU.shape, sigma ** 2 / 2)), rel=0.1)


def test_estimator_matches_the_true_relmse_for_heavy_tailed_noise():
    rng = np.random.default_rng(2)
    n = 16  # samples per half of exponential radiance: mean MU, variance MU^2
    a, b = (MU * rng.exponential(size=(n,) + MU.shape).mean(axis=0) for _ in range(2))
    assert estimate_rel_mse(a, b) == pytest.approx(_true_rel_mse(MU ** 2 / (2 * n)), rel=0.15)


def test_estimator_is_zero_without_noise():
    assert estimate_rel_mse(MU, MU) == 0.0


def test_doubling_stops_at_the_first_spp_below_the_threshold():
    sigma = 0.5
    out = adaptive_spp(_gaussian_halves(sigma, 3), threshold=1e-3, max_spp=1 << 16, start_spp=8)
    spps = [s for s, _ in out.history]
    assert spps == [8 * 2 ** i for i in range(len(spps))] and out.spp == spps[-1]
    assert out.converged and out.rel_mse <= 1e-3 < out.history[-2][1]
    expected = _true_rel_mse(np.full(MU.shape, sigma ** 2 / out.spp))  # samples were averaged in, not thrown away
    assert out.rel_mse == pytest.approx(expected, rel=0.15)
    assert out.halves[0].shape == MU.shape


def test_the_cap_ends_the_search_unconverged():
    out = adaptive_spp(_gaussian_halves(5.0, 4), threshold=1e-6, max_spp=100, start_spp=8)
    assert not out.converged and out.spp <= 100 and [s for s, _ in out.history] == [8, 16, 32, 64, 100]


def test_a_noisier_scene_gets_more_samples():
    quiet = adaptive_spp(_gaussian_halves(0.1, 5), 1e-3, 1 << 16, 8)
    loud = adaptive_spp(_gaussian_halves(1.0, 6), 1e-3, 1 << 16, 8)
    assert loud.spp >= 64 * quiet.spp  # variance x100: ~x100 spp, in powers of two


@pytest.mark.parametrize("kwargs", [dict(threshold=0.0, max_spp=64, start_spp=8),
                                    dict(threshold=0.1, max_spp=64, start_spp=7),
                                    dict(threshold=0.1, max_spp=4, start_spp=8)])
def test_bad_arguments_are_refused(kwargs):
    with pytest.raises(ValueError):
        adaptive_spp(_gaussian_halves(0.1, 0), **kwargs)
