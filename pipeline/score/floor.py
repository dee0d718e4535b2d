"""The reference noise floor: how far an item's own reference is from the converged image, and
the floor-corrected relMSE that takes it out.

Scored against a reference R = mu + e with e independent of the method's output x, the measured
squared error (x - R)^2 is, on average, the true (x - mu)^2 plus Var(R): every method's relMSE
carries the same offset. Per pixel and channel, V = Var(R) is estimated from independent halves:
the item's top rung halves A, B (L spp each) give D = (A - B) / 2 with E[D^2] = sigma^2 / (2 L)
for per-sample variance sigma^2, and a path-traced reference of the same scene at S spp has
Var(R) = sigma^2 / S, so V^ = D^2 * 2 L / S is unbiased and independent of R and x (other
samples). The item's floor is the mean over pixels and channels of V^ / (R^2 + eps), eps = 0.01.

The floor-corrected relMSE of x is the mean, over the pixels its trimmed relMSE keeps, of

    ((x - R)^2 - V^) / (R^2 + eps)  -  4 (x - R) R V^ / (R^2 + eps)^2

(channels averaged). The first term takes the offset out; the second is the second-order
(delta-method) term of 1 / (R^2 + eps) around mu: the reference's error also moves the
denominator, which correlates it with the numerator (more for a biased method). On Gaussian
noise over mu ~ U(0.05, 2) with the reference's relative error up to 12.5% (floor up to 0.7x the
method's true error) and methods biased by 0 to 10%, the corrected / true ratio is 0.97-1.01,
against 0.95-1.30 for the first term alone (``tests/score/test_floor.py``).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from pipeline.score.metrics import EPS
from pipeline.store.item import Item


@dataclass(frozen=True)
class NoiseFloor:
    """``value``: estimated relMSE of the item's reference; ``source``: how it was estimated;
    ``reference_spp``: the reference's total spp (None when the item does not record it)."""

    value: float
    source: str
    reference_spp: int | None


def reference_variance(item: Item) -> np.ndarray | None:
    """(H, W, 3) float64 estimate V^ of the variance of ``item``'s reference (module doc); None
    when the item records no path-traced reference spp (NFOR-style or noise-free references)."""
    ref = item.attrs.get("reference") or {}
    spp = ref.get("spp")
    if ref.get("kind", "path_traced") != "path_traced" or not spp or item.reference is None:
        return None
    top = item.ladder[-1]
    a, b = (np.asarray(item.half(h, top)["color"], dtype=np.float64) for h in ("A", "B"))
    return (0.5 * (a - b)) ** 2 * (2 * top) / spp


def noise_floor(item: Item) -> NoiseFloor:
    """The noise floor of ``item``'s reference: the mean of V^ / (R^2 + eps) (module doc)."""
    variance = reference_variance(item)
    ref = item.attrs.get("reference") or {}
    if variance is None:
        raise ValueError(f"item {item.index} has a {ref.get('kind')!r} reference without a recorded spp "
                         "(attrs.reference); only path-traced references have a noise floor to estimate")
    reference = np.asarray(item.reference, dtype=np.float64)
    top, spp = item.ladder[-1], ref["spp"]
    source = f"the item's halves at {2 * top} spp, scaled to the reference's {spp} spp"
    if ref.get("rel_mse_estimate") is not None:
        source += f" (its renderer's own estimate: {float(ref['rel_mse_estimate']):.3g})"
    return NoiseFloor(float((variance / (reference**2 + EPS)).mean()), source, spp)


def corrected_map(x: np.ndarray, reference: np.ndarray, variance: np.ndarray) -> np.ndarray:
    """(H, W) per-pixel floor-corrected relMSE of ``x`` against ``reference`` whose variance
    estimate is ``variance`` (all (H, W, 3) linear; module doc)."""
    x, r = np.asarray(x, dtype=np.float64), np.asarray(reference, dtype=np.float64)
    den = r**2 + EPS
    d = x - r
    return ((d**2 - variance) / den - 4.0 * d * r * variance / den**2).mean(axis=-1)
