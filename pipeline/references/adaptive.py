"""Adaptive reference spp: double the samples until the reference's estimated relMSE is below a
threshold, or a cap.

Estimator. A reference R = (A + B) / 2 from two independent halves has the error R - mu, and the
halves' half-difference D = (A - B) / 2 has E[D^2] = (Var A + Var B) / 4 = E[(R - mu)^2]: D^2 is an
unbiased per-pixel estimate of R's squared error, so

    relMSE^ = mean over pixels and channels of D^2 / (R^2 + eps),  eps = 0.01,

estimates the metric's mean((R - mu)^2 / (mu^2 + eps)) without knowing mu. With equal half
variances D and R are uncorrelated, so the estimate's bias is that of 1 / (R^2 + eps) for
1 / (mu^2 + eps): E[R^2] = mu^2 + Var R pulls it down, Jensen's inequality up, and the two nearly
cancel. Subtracting D^2 from R^2 (an unbiased mu^2) only adds noise to the denominator: on
Gaussian noise over mu ~ U(0, 2) the estimate/true ratio is 0.92-1.0 for true relMSE 4e-4 to 0.34
this way, against 0.93-2.5 with the subtraction.
"""
from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

EPS = 0.01  # the relMSE metric's denominator offset

#: ``render_halves(spp) -> (A, B)``: fresh, independent halves of spp / 2 samples each,
#: (H, W, 3) float32 linear; every call must use new samples (e.g. a new seed).
RenderHalves = Callable[[int], tuple[np.ndarray, np.ndarray]]


def estimate_rel_mse(a: np.ndarray, b: np.ndarray, eps: float = EPS) -> float:
    """relMSE^ of the reference (A + B) / 2 from its halves ``a``, ``b`` (H, W, C) (module doc)."""
    a64, b64 = np.asarray(a, dtype=np.float64), np.asarray(b, dtype=np.float64)
    return float(np.mean((0.5 * (a64 - b64)) ** 2 / ((0.5 * (a64 + b64)) ** 2 + eps)))


@dataclass
class AdaptiveResult:
    """``spp``: chosen total spp; ``rel_mse``: its estimate; ``converged``: below the threshold
    (else the cap was hit); ``history``: (total spp, estimate) after every doubling; ``halves``:
    the accumulated (A, B) at ``spp``."""

    spp: int
    rel_mse: float
    converged: bool
    history: list[tuple[int, float]] = field(default_factory=list)
    halves: tuple[np.ndarray, np.ndarray] | None = None


def adaptive_spp(render_halves: RenderHalves, threshold: float, max_spp: int, start_spp: int) -> AdaptiveResult:
    """Render ``start_spp`` total samples, then keep doubling (rendering only the new samples and
    averaging them in) until ``estimate_rel_mse`` <= ``threshold`` or the total reaches
    ``max_spp``. Spps are even (two halves); the last step is cut so as not to exceed ``max_spp``."""
    if threshold <= 0:
        raise ValueError(f"threshold must be > 0, got {threshold}")
    if start_spp < 2 or start_spp % 2 or max_spp < start_spp:
        raise ValueError(f"need an even start_spp >= 2 and max_spp >= start_spp (got {start_spp}, {max_spp})")
    total, a, b = 0, None, None
    history: list[tuple[int, float]] = []
    step = start_spp
    while True:
        new_a, new_b = (np.asarray(x, dtype=np.float64) for x in render_halves(step))
        a = new_a if a is None else (a * total + new_a * step) / (total + step)
        b = new_b if b is None else (b * total + new_b * step) / (total + step)
        total += step
        estimate = estimate_rel_mse(a, b)
        history.append((total, estimate))
        if estimate <= threshold or total + 2 > max_spp:
            halves = (a.astype(np.float32), b.astype(np.float32))
            return AdaptiveResult(total, estimate, estimate <= threshold, history, halves)
        step = min(total, (max_spp - total) // 2 * 2)
