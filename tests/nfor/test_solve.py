"""Batched normal-equation solves: exact where well posed, safe where degenerate."""
import torch

from pipeline.nfor.solve import solve_normal_equations


def _system(x: torch.Tensor, y: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
    return x.transpose(1, 2) @ x, x.transpose(1, 2) @ y


def test_recovers_least_squares_coefficients():
    g = torch.Generator().manual_seed(0)
    x = torch.cat([torch.ones(5, 40, 1), torch.randn(5, 40, 3, generator=g)], dim=2)
    beta = torch.randn(5, 4, 2, generator=g)
    got, stats = solve_normal_equations(*_system(x, x @ beta), ridge=0.0)
    torch.testing.assert_close(got, beta, rtol=1e-4, atol=1e-4)
    assert (stats.windows, stats.constant_columns, stats.fallbacks) == (5, 0, 0)


def test_constant_feature_is_dropped_and_fit_is_unchanged():
    x = torch.cat([torch.ones(1, 30, 1), torch.linspace(-1, 1, 30).reshape(1, 30, 1), torch.zeros(1, 30, 1)], dim=2)
    y = 2.0 + 3.0 * x[..., 1:2]
    got, stats = solve_normal_equations(*_system(x, y), ridge=1e-4)
    assert torch.isfinite(got).all() and got[0, 2, 0] == 0.0
    torch.testing.assert_close(x @ got, y, rtol=1e-3, atol=1e-3)
    assert stats.constant_columns == 1 and stats.fallbacks == 0


def test_failed_factorisation_falls_back_to_the_pseudo_inverse_and_is_counted():
    a = torch.tensor([[[1.0, 0.0], [0.0, 1.0]], [[1.0, 2.0], [2.0, 1.0]]])  # second: indefinite
    b = torch.ones(2, 2, 1)
    got, stats = solve_normal_equations(a, b, ridge=0.0)
    assert stats.fallbacks == 1 and torch.isfinite(got).all()
    torch.testing.assert_close(got[1], torch.linalg.pinv(a[1]) @ b[1])


def test_all_zero_window_gives_zero_not_nan():
    a = torch.zeros(1, 4, 4)
    a[0, 0, 0] = 1e-4  # only the centre weight
    got, _ = solve_normal_equations(a, torch.zeros(1, 4, 3), ridge=1e-4)
    assert torch.equal(got, torch.zeros(1, 4, 3))
