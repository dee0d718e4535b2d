"""Evaluation report: rows other tools can read without our code."""
from __future__ import annotations

from pydantic import Field

from schemas.base import StrictModel


class ResultRow(StrictModel):
    """One method on one scene at one total spp, averaged over the held-out items.
    ``seconds_per_mpx`` is the denoise wall time per megapixel (0 for the noisy input).
    ``n_items`` is how many items were averaged. ``nonfinite_values`` counts NaN/inf output values
    (pixels x channels, summed over items) and ``nonfinite_items`` the items with any; metrics of
    those items are computed with the non-finite values replaced by 0, so a row with
    ``nonfinite_items > 0`` is flagged, never silently clean."""

    method: str
    scene: str
    spp: int = Field(ge=1)
    relmse: float
    mape: float
    ssim: float
    psnr: float
    seconds_per_mpx: float
    n_items: int = Field(1, ge=1)
    nonfinite_values: int = Field(0, ge=0)
    nonfinite_items: int = Field(0, ge=0)


class EvaluationReport(StrictModel):
    store: str
    model: str | None = None
    variant: str
    items: list[int]
    results: list[ResultRow]
