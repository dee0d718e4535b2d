"""The reference noise floor: how far an item's own reference is from the converged image.

Scored against a reference R with error R - mu, a method's measured relMSE is, on average, its
true relMSE plus R's own (the errors are independent), so differences between methods smaller
than R's relMSE say nothing. Per item it is estimated, in order of preference, from

- an adaptive reference's recorded estimate (``reference.rel_mse_estimate``, from its halves);
- the item's own half buffers at the top rung: ``estimate_rel_mse(A, B)`` estimates the relMSE of
  (A + B) / 2 at that total spp, and a path-traced reference of the same scene at S spp has the
  same per-sample variance, so its relMSE is that estimate times (top total spp) / S.
"""
from __future__ import annotations

from dataclasses import dataclass

from pipeline.references.adaptive import estimate_rel_mse
from pipeline.store.item import Item


@dataclass(frozen=True)
class NoiseFloor:
    """``value``: estimated relMSE of the item's reference; ``source``: how it was estimated;
    ``reference_spp``: the reference's total spp (None when the item does not record it)."""

    value: float
    source: str
    reference_spp: int | None


def noise_floor(item: Item) -> NoiseFloor:
    """The noise floor of ``item``'s reference (module doc)."""
    ref = item.attrs.get("reference") or {}
    spp = ref.get("spp")
    if ref.get("rel_mse_estimate") is not None:
        return NoiseFloor(float(ref["rel_mse_estimate"]), "the adaptive reference's own estimate", spp)
    if ref.get("kind", "path_traced") != "path_traced" or not spp:
        raise ValueError(f"item {item.index} has a {ref.get('kind')!r} reference without a recorded spp "
                         "(attrs.reference); only path-traced references have a noise floor to estimate")
    top = item.ladder[-1]
    a, b = item.half("A", top)["color"], item.half("B", top)["color"]
    value = estimate_rel_mse(a, b) * (2 * top) / spp
    return NoiseFloor(value, f"the item's halves at {2 * top} spp, scaled to the reference's {spp} spp", spp)
