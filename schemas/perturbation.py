"""One sampled perturbation: every sampled value, so an item can be re-created exactly."""
from __future__ import annotations

from typing import Literal

from pydantic import Field

from schemas.base import StrictModel
from schemas.spec import RGB, Vec3


class CameraSample(StrictModel):
    origin: Vec3
    target: Vec3
    up: Vec3
    fov_deg: float = Field(gt=0.0, lt=180.0)


class MaterialSample(StrictModel):
    family: Literal["diffuse", "metal"]
    base_color: RGB
    roughness: float = Field(ge=0.0, le=1.0)
    metallic: float = Field(ge=0.0, le=1.0)


class Perturbation(StrictModel):
    index: int = Field(ge=0)
    seed: int = Field(ge=0, description="render seed derived from the space's seed and index")
    camera: CameraSample
    materials: dict[str, MaterialSample] = Field(default_factory=dict)
