"""Render settings shared by every item of a dataset.

Compatibility (docs/dataset-format.md, "Compatibility"): the render settings are versioned by
their fields. A field added after stores existed is marked ``Since(version)`` and defaults to how
those stores were rendered; at that default it stays out of the render fingerprint, so they keep
theirs and stay resumable.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Annotated, Literal

from pydantic import Field, ValidationInfo, field_validator, model_validator

from schemas.base import StrictModel

#: Most samples per pixel of one ladder rung (per half) and of a reference.
MAX_LADDER_SPP = 65536
MAX_REFERENCE_SPP = 2**20
#: Most samples one item may trace (halves plus reference): about 6 h on 2 CPU cores.
MAX_ITEM_SAMPLES = 2**36
#: Render throughput used for the cost estimates in errors: llvm_ad_rgb on 2 CPU cores, all
#: features (shared/notes/mitsuba-rendering.md section 7); a GPU is one to two orders faster.
NOMINAL_SAMPLES_PER_S = 3e6


@dataclass(frozen=True)
class Since:
    """Marks a render setting added in render-settings ``version`` (1: the first stores); stores
    written before it were rendered as its default (``Annotated[type, Since(n)]``)."""

    version: int


def _cost(samples: float) -> str:
    """``samples`` as render time at ``NOMINAL_SAMPLES_PER_S``."""
    return f"{samples:.3g} samples, about {samples / NOMINAL_SAMPLES_PER_S / 3600:.3g} h on 2 CPU cores"


def _spp_below(spp: int, maximum: int, what: str, pixels: int) -> int:
    """``spp``, or a ValueError giving the cost of ``spp`` over ``pixels`` when above ``maximum``."""
    if spp > maximum:
        raise ValueError(f"{what} {spp} is above the maximum {maximum} spp ({spp} spp over {pixels} px is "
                         f"{_cost(float(spp) * pixels)})")
    return spp


class ReferenceSettings(StrictModel):
    """How items' references are made (as the KPCN thesis, Vogels 2016, makes them). ``kind`` applies to training items:
    ``nfor`` (default: NFOR of two fresh half buffers at ``nfor_spp_factor`` x the top ladder
    rung each, i.e. that factor x the top rung's full spp; cheap, and only ever trained on) or
    ``path_traced``. Validation and test items (what models are selected
    and reported on) always get a path-traced reference. A path-traced reference's spp is chosen
    per item with ``rel_mse_threshold`` set (the default): doubling, from 4x the top rung, until
    its relMSE estimated from low-resolution probes is below the threshold, or ``max_spp``;
    with the threshold null it is ``reference_spp``. The default threshold, 5e-4, is the rule
    "a reference at least ~3x more accurate than the best method at the top rung" for the
    built-in scenes (OIDN and our models score 1.3e-3 to 2e-3 at 64 spp there); the report draws
    each item's estimate as the noise floor. With ``input_fraction`` set, a validation or test
    reference is judged against what it will judge instead: rendered at full size in two
    independent halves, doubling, until the relMSE estimated from those halves is below
    ``input_fraction`` x the item's own top-rung input relMSE (estimated from its halves), or
    ``max_spp`` (``pipeline.references.judged``); ``validation_fraction`` and
    ``validation_max_spp`` set a larger fraction and a lower cap for validation items alone
    (they select checkpoints, not rank methods)."""

    kind: Literal["path_traced", "nfor"] = "nfor"
    # titles, not descriptions: one line each in a form
    rel_mse_threshold: float | None = Field(5e-4, gt=0, title="Target relMSE of path-traced references (null: a "
                                                            "fixed reference_spp)")
    max_spp: int = Field(8192, ge=2, title=f"Most total spp of an adaptive reference (at most {MAX_REFERENCE_SPP})")
    probe_resolution: int = Field(32, ge=8, le=1024, title="Width in pixels of the spp probes")
    nfor_spp_factor: Annotated[int, Since(2)] = Field(
        2, ge=1, le=16, title="NFOR-style references: spp as a multiple of the top rung's full spp (2, the "
                              "thesis's; benchmarks/references.py measures cost and error)")
    input_fraction: Annotated[float | None, Since(3)] = Field(
        None, gt=0, lt=1, title="Validation/test references: traced until their relMSE is this fraction of "
                                "the item's top-rung input relMSE (null: rel_mse_threshold)")
    validation_fraction: Annotated[float | None, Since(4)] = Field(
        None, gt=0, lt=1, title="Validation references only: their input_fraction (null: input_fraction's)")
    validation_max_spp: Annotated[int | None, Since(4)] = Field(
        None, ge=2, title="Validation references only: their max_spp (null: max_spp)")

    def judged_fraction(self, split: str) -> float | None:
        """The input fraction an item of ``split`` is judged to (None: not a judged reference).
        Validation references rank one model's checkpoints against each other, whose shared floor
        cancels in the comparison, so they may stop earlier than the test references that rank
        methods (``validation_fraction``)."""
        if split == "train" or self.input_fraction is None:
            return None
        return self.validation_fraction if split == "validation" and self.validation_fraction else self.input_fraction

    def judged_max_spp(self, split: str) -> int:
        """The most spp a judged reference of ``split`` may take (``validation_max_spp`` for
        validation items, else ``max_spp``)."""
        return self.validation_max_spp if split == "validation" and self.validation_max_spp else self.max_spp

    def nfor_half_spp(self, spp_ladder: list[int]) -> int:
        """spp of each of an NFOR-style reference's two halves for a ladder (per-half spp)."""
        return self.nfor_spp_factor * spp_ladder[-1]

    @field_validator("max_spp")
    @classmethod
    def _max_spp(cls, v: int) -> int:
        return _spp_below(v, MAX_REFERENCE_SPP, "max_spp", 10**6)


class RenderSettings(StrictModel):
    """Resolution in pixels; ``spp_ladder`` are per-half-buffer sample counts (rung s: halves A
    and B each hold s spp, their average holds 2s spp); ``reference_spp`` is the true
    path-traced reference's total spp for validation items (and training items, by default);
    ``reference`` chooses NFOR-style or adaptive-spp references instead."""

    width: int = Field(64, ge=8, le=8192, title="Width (px)")
    height: int = Field(64, ge=8, le=8192, title="Height (px)")
    spp_ladder: list[int] = Field(default_factory=lambda: [1, 2, 4, 8, 16, 32], min_length=1, max_length=17,
                                  title=f"Spp ladder: per-half spp of each rung (at most {MAX_LADDER_SPP})")
    max_depth: int = Field(8, ge=1, le=64)
    reference_spp: int = Field(1024, ge=2, title=f"Reference spp (at most {MAX_REFERENCE_SPP})")
    reference: ReferenceSettings = Field(ReferenceSettings(), description="training items: NFOR-style or path "
                                         "traced; validation and test items: path traced to a target relMSE")

    @field_validator("spp_ladder")
    @classmethod
    def _increasing(cls, v: list[int], info: ValidationInfo) -> list[int]:
        if any(s < 1 for s in v) or any(b <= a for a, b in zip(v, v[1:])):
            raise ValueError("spp_ladder must be strictly increasing positive integers, e.g. [1, 2, 4, 8]")
        pixels = info.data.get("width", 1) * info.data.get("height", 1)
        _spp_below(v[-1], MAX_LADDER_SPP, "the top rung (per half)", pixels)
        return v

    @field_validator("reference_spp")
    @classmethod
    def _reference_spp(cls, v: int, info: ValidationInfo) -> int:
        return _spp_below(v, MAX_REFERENCE_SPP, "reference_spp", info.data.get("width", 1) * info.data.get("height", 1))

    @model_validator(mode="after")
    def _affordable(self) -> RenderSettings:
        top = self.spp_ladder[-1]
        ref = max(self.reference_spp, self.reference.max_spp if self.reference.rel_mse_threshold else 0,
                  2 * self.reference.nfor_half_spp(self.spp_ladder))
        samples = self.width * self.height * (2 * top + ref)
        if samples > MAX_ITEM_SAMPLES:
            raise ValueError(f"one item would trace up to {_cost(samples)} ({self.width}x{self.height} px x (2 halves "
                             f"x {top} + reference {ref}) spp), above the maximum {MAX_ITEM_SAMPLES:.3g} samples; "
                             "lower width/height, spp_ladder or reference_spp / reference.max_spp")
        return self
