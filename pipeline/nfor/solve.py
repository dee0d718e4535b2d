"""Batched weighted least squares through small normal equations, robust to degenerate windows."""
from __future__ import annotations

from dataclasses import dataclass

import torch

#: A design column whose weighted energy is below this fraction of the constant column's
#: (a feature constant over the window, to float32 precision) is dropped: its coefficient is 0.
CONSTANT_COLUMN_TOL = 1e-10


@dataclass
class SolveStats:
    """Counts over solved windows: ``constant_columns`` had at least one dropped column;
    ``fallbacks`` failed the Cholesky factorisation and were solved by pseudo-inverse."""

    windows: int = 0
    constant_columns: int = 0
    fallbacks: int = 0

    def __iadd__(self, other: SolveStats) -> SolveStats:
        self.windows += other.windows
        self.constant_columns += other.constant_columns
        self.fallbacks += other.fallbacks
        return self


def solve_normal_equations(a: torch.Tensor, b: torch.Tensor, ridge: float) -> tuple[torch.Tensor, SolveStats]:
    """Solve (a + ridge) x = b for a batch of symmetric positive semi-definite ``a`` (B, d, d)
    whose column 0 is the constant regressor (a[:, 0, 0] > 0), ``b`` (B, d, m); returns x (B, d, m)
    in ``b``'s dtype and the counts.

    In float64, ``a`` is Jacobi-scaled to unit diagonal (so the ridge is relative: it shrinks
    each slope by about 1 / (1 + ridge), whatever the feature's units), columns that are
    constant over the window are dropped, ``ridge`` is added to the diagonal except the
    intercept's, and the system is solved by Cholesky; where that fails (not positive
    definite), by the pseudo-inverse."""
    a64, b64 = a.to(torch.float64, copy=True), b.to(torch.float64, copy=True)  # scaled in place below
    diag = a64.diagonal(dim1=-2, dim2=-1)
    active = diag > CONSTANT_COLUMN_TOL * diag[:, :1]
    inv_scale = torch.where(active, diag.rsqrt(), 0.0)  # diag >= 0: a sum of squares
    scaled = a64.mul_(inv_scale[:, :, None]).mul_(inv_scale[:, None, :])
    # unit diagonal + ridge (not on the intercept: a constant colour stays exact); dropped: 1
    scaled.diagonal(dim1=-2, dim2=-1).copy_(active * _ridges(ridge, a.shape[-1], a64.device)).add_(1.0)
    rhs = b64.mul_(inv_scale[:, :, None])
    chol, info = torch.linalg.cholesky_ex(scaled)
    z = torch.cholesky_solve(rhs, chol)
    n_failed = int(torch.count_nonzero(info))
    if n_failed:
        failed = info != 0
        z[failed] = torch.linalg.pinv(scaled[failed], hermitian=True) @ rhs[failed]
    stats = SolveStats(windows=a.shape[0], constant_columns=a.shape[0] - int(active.all(dim=1).sum()),
                       fallbacks=n_failed)
    return z.mul_(inv_scale[:, :, None]).to(b.dtype), stats


def _ridges(ridge: float, d: int, device: torch.device) -> torch.Tensor:
    """(d,) float64: ``ridge`` on every diagonal element but the intercept's."""
    out = torch.full((d,), ridge, dtype=torch.float64, device=device)
    out[0] = 0.0
    return out
