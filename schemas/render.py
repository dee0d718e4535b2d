"""Render settings shared by every item of a dataset."""
from __future__ import annotations

from typing import Literal

from pydantic import Field, field_validator

from schemas.base import StrictModel


class ReferenceSettings(StrictModel):
    """How items' references are made. ``kind`` applies to training items: ``path_traced`` (a
    high-spp render) or ``nfor`` (NFOR of two fresh half buffers at 2x the top ladder rung each);
    validation items always get a path-traced reference. With ``rel_mse_threshold`` set, a
    path-traced reference's spp is chosen per item by doubling, from 4x the top rung, until its
    relMSE estimated from low-resolution probes is below the threshold, or ``max_spp``; unset,
    it is ``reference_spp``."""

    kind: Literal["path_traced", "nfor"] = "path_traced"
    rel_mse_threshold: float | None = Field(None, gt=0, description="target relMSE of path-traced references")
    max_spp: int = Field(65536, ge=2, description="cap on an adaptive reference's total spp")
    probe_resolution: int = Field(32, ge=8, le=1024, description="width in pixels of the spp probes")


class RenderSettings(StrictModel):
    """Resolution in pixels; ``spp_ladder`` are per-half-buffer sample counts (rung s: halves A
    and B each hold s spp, their average holds 2s spp); ``reference_spp`` is the true
    path-traced reference's total spp for validation items (and training items, by default);
    ``reference`` chooses NFOR-style or adaptive-spp references instead."""

    width: int = Field(64, ge=8, le=8192)
    height: int = Field(64, ge=8, le=8192)
    spp_ladder: list[int] = Field(default_factory=lambda: [1, 2, 4, 8, 16, 32], min_length=1)
    max_depth: int = Field(8, ge=1, le=64)
    reference_spp: int = Field(1024, ge=2)
    reference: ReferenceSettings = ReferenceSettings()

    @field_validator("spp_ladder")
    @classmethod
    def _increasing(cls, v: list[int]) -> list[int]:
        if any(s < 1 for s in v) or any(b <= a for a, b in zip(v, v[1:])):
            raise ValueError("spp_ladder must be strictly increasing positive integers, e.g. [1, 2, 4, 8]")
        return v
