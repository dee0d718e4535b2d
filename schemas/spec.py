"""Perturbation space: the per-scene space that dataset items are sampled from (seed ch. 6.2)."""
from __future__ import annotations

from typing import Annotated, Literal

from pydantic import Field, model_validator

from schemas.base import StrictModel

Vec3 = Annotated[list[float], Field(min_length=3, max_length=3)]
RGB = Annotated[list[Annotated[float, Field(ge=0.0, le=1.0)]], Field(min_length=3, max_length=3)]


class Range(StrictModel):
    """Closed interval [min, max], sampled uniformly."""

    min: float
    max: float

    @model_validator(mode="after")
    def _ordered(self) -> "Range":
        if self.min > self.max:
            raise ValueError(f"min ({self.min}) must be <= max ({self.max}); swap them")
        return self


class Box(StrictModel):
    """Axis-aligned box of camera positions in scene units (metres), Y up."""

    min: Vec3
    max: Vec3
    weight: float = Field(1.0, gt=0.0, description="relative probability of choosing this box")

    @model_validator(mode="after")
    def _ordered(self) -> "Box":
        for axis, lo, hi in zip("xyz", self.min, self.max):
            if lo > hi:
                raise ValueError(f"min.{axis} ({lo}) must be <= max.{axis} ({hi}): the box is inverted")
        return self


class FovRange(Range):
    """Horizontal field of view in degrees, inside (0, 180)."""

    @model_validator(mode="after")
    def _in_bounds(self) -> "FovRange":
        if not (0.0 < self.min and self.max < 180.0):
            raise ValueError("field of view must lie inside (0, 180) degrees")
        return self


class DiffuseFamily(StrictModel):
    """Diffuse colour: RGB drawn uniformly per channel in [color_min, color_max]."""

    family: Literal["diffuse"] = "diffuse"
    weight: float = Field(1.0, gt=0.0)
    color_min: RGB = [0.05, 0.05, 0.05]
    color_max: RGB = [0.9, 0.9, 0.9]
    roughness: Range = Range(min=0.5, max=1.0)


class MetalFamily(StrictModel):
    """Rough metal: base colour in [color_min, color_max], metallic 1, roughness in range."""

    family: Literal["metal"] = "metal"
    weight: float = Field(1.0, gt=0.0)
    color_min: RGB = [0.5, 0.5, 0.5]
    color_max: RGB = [1.0, 1.0, 1.0]
    roughness: Range = Range(min=0.05, max=0.5)


MaterialFamily = Annotated[DiffuseFamily | MetalFamily, Field(discriminator="family")]


class MaterialSlot(StrictModel):
    """Weighted choice of material families for one material of the scene."""

    choices: list[MaterialFamily] = Field(min_length=1)


class PerturbationSpace(StrictModel):
    """Everything that varies between dataset items of one scene. Sampling is a pure function
    of (space, seed, index): see ``pipeline.perturb.sampling``."""

    kind: Literal["perturbation_space"] = "perturbation_space"
    scene: str = Field(min_length=1, description="built-in scene name or path to a .usd/.usda file")
    hotspots: list[Vec3] = Field(min_length=1, description="look-at targets, one chosen uniformly")
    camera_boxes: list[Box] = Field(min_length=1, description="camera position boxes, chosen by weight")
    fov_deg: FovRange = FovRange(min=40.0, max=60.0)
    up: Vec3 = [0.0, 1.0, 0.0]
    materials: dict[str, MaterialSlot] = Field(
        default_factory=dict, description="material slot (USD material name) -> families")
    count: int = Field(8, ge=1, description="number of perturbations (dataset items)")
    seed: int = Field(0, ge=0)
