import numpy as np
import pytest
import torch

from pipeline.score.metrics import ssim as metric_ssim
from pipeline.train.loss import LOSSES, l1, mape, mse, relmse
from pipeline.train.ssim import ms_ssim, ssim


def _pair(h: int = 5, w: int = 4, seed: int = 0) -> tuple[torch.Tensor, torch.Tensor]:
    g = torch.Generator().manual_seed(seed)
    return torch.rand(2, 3, h, w, generator=g) * 4, torch.rand(2, 3, h, w, generator=g) * 4


def test_per_pixel_losses_match_their_formulas():
    x, y = _pair()
    xn, yn = x.double().numpy(), y.double().numpy()
    np.testing.assert_allclose(float(mse(x, y)), np.mean((xn - yn) ** 2), rtol=1e-5)
    np.testing.assert_allclose(float(l1(x, y)), np.mean(np.abs(xn - yn)), rtol=1e-5)
    np.testing.assert_allclose(float(mape(x, y)), np.mean(np.abs(xn - yn) / (np.abs(yn) + 1e-2)), rtol=1e-5)
    np.testing.assert_allclose(float(relmse(x, y)), np.mean((xn - yn) ** 2 / (yn * yn + 1e-2)), rtol=1e-5)


def test_ssim_equals_the_evaluation_metric():
    g = torch.Generator().manual_seed(1)
    y = 0.01 + 1.5 * torch.rand(1, 3, 20, 23, generator=g)  # above the tone-map floor, some above 1
    x = (y + 0.3 * torch.randn(1, 3, 20, 23, generator=g)).clamp_min(0.01)
    expected = metric_ssim(x[0].permute(1, 2, 0).numpy(), y[0].permute(1, 2, 0).numpy())
    assert float(ssim(x.double(), y.double())) == pytest.approx(expected, abs=1e-9)


@pytest.mark.parametrize("name", list(LOSSES))
def test_every_loss_is_zero_at_the_reference_and_has_finite_gradients(name):
    x, y = _pair(32, 32)
    x[0, 0, :4] = 0.0  # black pixels: the tone map's floor keeps SSIM's gradient finite
    y[0, 0, :4] = 0.0
    fn = LOSSES[name]
    assert float(fn(y, y)) == pytest.approx(0.0, abs=1e-6)
    x.requires_grad_(True)
    value = fn(x, y)
    value.backward()
    assert value > 0 and torch.isfinite(x.grad).all() and x.grad.abs().sum() > 0


def test_ms_ssim_falls_with_noise_on_any_size():
    g = torch.Generator().manual_seed(2)
    y = torch.rand(1, 3, 16, 16, generator=g)
    values = [float(ms_ssim((y + s * torch.randn(y.shape, generator=g)).clamp_min(0), y)) for s in (0.0, 0.05, 0.3)]
    assert values[0] == pytest.approx(1.0) and values[0] > values[1] > values[2]
    assert 0 < float(ms_ssim(torch.rand(1, 3, 5, 7), torch.rand(1, 3, 5, 7))) <= 1
