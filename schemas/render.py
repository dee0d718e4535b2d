"""Render settings shared by every item of a dataset."""
from __future__ import annotations

from pydantic import Field, field_validator

from schemas.base import StrictModel


class RenderSettings(StrictModel):
    """Resolution in pixels; ``spp_ladder`` are per-half-buffer sample counts (rung s: halves A
    and B each hold s spp, their average holds 2s spp); ``reference_spp`` is the true
    path-traced reference's total spp for validation items."""

    width: int = Field(64, ge=8, le=8192)
    height: int = Field(64, ge=8, le=8192)
    spp_ladder: list[int] = Field(default_factory=lambda: [1, 2, 4, 8, 16, 32], min_length=1)
    max_depth: int = Field(8, ge=1, le=64)
    reference_spp: int = Field(1024, ge=2)

    @field_validator("spp_ladder")
    @classmethod
    def _increasing(cls, v: list[int]) -> list[int]:
        if any(s < 1 for s in v) or any(b <= a for a, b in zip(v, v[1:])):
            raise ValueError("spp_ladder must be strictly increasing positive integers, e.g. [1, 2, 4, 8]")
        return v
