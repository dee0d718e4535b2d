"""Render settings shared by every item of a dataset."""
from __future__ import annotations

from typing import Literal

from pydantic import Field, field_validator, model_validator

from schemas.base import StrictModel

#: Most samples per pixel of one ladder rung (per half) and of a reference.
MAX_LADDER_SPP = 65536
MAX_REFERENCE_SPP = 2**20
#: Most samples one item may trace (halves plus reference): about 6 h on 2 CPU cores.
MAX_ITEM_SAMPLES = 2**36
#: Render throughput used for the cost estimates in errors: llvm_ad_rgb on 2 CPU cores, all
#: features (shared/notes/mitsuba-rendering.md section 7); a GPU is one to two orders faster.
NOMINAL_SAMPLES_PER_S = 3e6


class ReferenceSettings(StrictModel):
    """How items' references are made (the seed's design). ``kind`` applies to training items:
    ``nfor`` (default: NFOR of two fresh half buffers at 2x the top ladder rung each; cheap, and
    only ever trained on) or ``path_traced``. Validation and test items (what models are selected
    and reported on) always get a path-traced reference. A path-traced reference's spp is chosen
    per item with ``rel_mse_threshold`` set (the default): doubling, from 4x the top rung, until
    its relMSE estimated from low-resolution probes is below the threshold, or ``max_spp``;
    with the threshold null it is ``reference_spp``. The default threshold, 5e-4, is the rule
    "a reference at least ~3x more accurate than the best method at the top rung" for the
    built-in scenes (OIDN and our models score 1.3e-3 to 2e-3 at 64 spp there); the report draws
    each item's estimate as the noise floor."""

    kind: Literal["path_traced", "nfor"] = "nfor"
    rel_mse_threshold: float | None = Field(5e-4, gt=0, description="target relMSE of path-traced references "
                                                                  "(null: a fixed reference_spp)")
    max_spp: int = Field(8192, ge=2, le=MAX_REFERENCE_SPP, description="cap on an adaptive reference's total spp")
    probe_resolution: int = Field(32, ge=8, le=1024, description="width in pixels of the spp probes")


class RenderSettings(StrictModel):
    """Resolution in pixels; ``spp_ladder`` are per-half-buffer sample counts (rung s: halves A
    and B each hold s spp, their average holds 2s spp); ``reference_spp`` is the true
    path-traced reference's total spp for validation items (and training items, by default);
    ``reference`` chooses NFOR-style or adaptive-spp references instead."""

    width: int = Field(64, ge=8, le=8192)
    height: int = Field(64, ge=8, le=8192)
    spp_ladder: list[int] = Field(default_factory=lambda: [1, 2, 4, 8, 16, 32], min_length=1, max_length=17)
    max_depth: int = Field(8, ge=1, le=64)
    reference_spp: int = Field(1024, ge=2, le=MAX_REFERENCE_SPP)
    reference: ReferenceSettings = ReferenceSettings()

    @field_validator("spp_ladder")
    @classmethod
    def _increasing(cls, v: list[int]) -> list[int]:
        if any(s < 1 for s in v) or any(b <= a for a, b in zip(v, v[1:])):
            raise ValueError("spp_ladder must be strictly increasing positive integers, e.g. [1, 2, 4, 8]")
        if v[-1] > MAX_LADDER_SPP:
            raise ValueError(f"spp_ladder's top rung {v[-1]} is above the maximum {MAX_LADDER_SPP} spp per half")
        return v

    @model_validator(mode="after")
    def _affordable(self) -> RenderSettings:
        top = self.spp_ladder[-1]
        ref = max(self.reference_spp, self.reference.max_spp if self.reference.rel_mse_threshold else 0, 4 * top)
        samples = self.width * self.height * (2 * top + ref)
        if samples > MAX_ITEM_SAMPLES:
            hours = samples / NOMINAL_SAMPLES_PER_S / 3600
            raise ValueError(
                f"one item would trace up to {samples:.3g} samples ({self.width}x{self.height} px x (2 halves x {top} "
                f"+ reference {ref}) spp), above the maximum {MAX_ITEM_SAMPLES:.3g}: about {hours:.0f} h per item "
                f"at {NOMINAL_SAMPLES_PER_S / 1e6:g} Msamples/s (2 CPU cores); lower width/height, spp_ladder or "
                "reference_spp / reference.max_spp")
        return self
