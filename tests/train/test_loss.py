import numpy as np
import torch

from pipeline.train.loss import mape, relmse


def test_losses_match_their_formulas():
    g = torch.Generator().manual_seed(0)
    x, y = torch.rand(2, 3, 5, 4, generator=g) * 4, torch.rand(2, 3, 5, 4, generator=g) * 4
    xn, yn = x.double().numpy(), y.double().numpy()
    np.testing.assert_allclose(float(mape(x, y)), np.mean(np.abs(xn - yn) / (np.abs(yn) + 1e-2)), rtol=1e-5)
    np.testing.assert_allclose(float(relmse(x, y)), np.mean((xn - yn) ** 2 / (yn * yn + 1e-2)), rtol=1e-5)
    assert float(mape(y, y)) == 0.0 and float(relmse(y, y)) == 0.0
