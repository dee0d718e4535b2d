"""One sampled perturbation: every sampled value, so an item can be re-created exactly, and the
record of the pruning that accepted it. Units as in ``schemas.spec`` (metres, degrees, linear RGB)."""
from __future__ import annotations

from typing import Annotated, Literal

from pydantic import Field

from schemas.base import StrictModel
from schemas.spec import RGB, Vec3

NonNegative = Annotated[float, Field(ge=0.0)]
Color = Annotated[list[NonNegative], Field(min_length=3, max_length=3)]
Unit = Annotated[float, Field(ge=0.0, le=1.0)]
Length = Annotated[float, Field(gt=0.0, description="metres")]


class CameraSample(StrictModel):
    """Perspective camera: ``up`` is rotated by ``roll_deg`` about the view direction when the
    camera is set up; ``box`` and ``hotspot`` index the space's lists."""

    origin: Vec3
    target: Vec3
    up: Vec3
    fov_deg: float = Field(gt=0.0, lt=180.0)
    roll_deg: float = Field(0.0, ge=-360.0, le=360.0)
    box: int = Field(0, ge=0)
    hotspot: int = Field(0, ge=0)


class DiffuseSample(StrictModel):
    family: Literal["diffuse"] = "diffuse"
    base_color: RGB
    roughness: Unit
    metallic: Unit = 0.0


class MetalSample(StrictModel):
    family: Literal["metal"] = "metal"
    base_color: RGB
    roughness: Unit
    metallic: Unit = 1.0


class WoodSample(StrictModel):
    family: Literal["wood"] = "wood"
    base_color: RGB
    dark: Unit
    ring_period_m: Length
    grain_angle_deg: float
    roughness: Unit
    texture_seed: int = Field(ge=0)


class ParquetSample(StrictModel):
    family: Literal["parquet"] = "parquet"
    base_color: RGB
    plank_width_m: Length
    plank_length_m: Length
    variation: Unit
    roughness: Unit
    texture_seed: int = Field(ge=0)


class TilesSample(StrictModel):
    family: Literal["tiles"] = "tiles"
    base_color: RGB
    grout_color: RGB
    tile_size_m: Length
    grout_width_m: Length
    variation: Unit
    roughness: Unit
    grout_roughness: Unit
    texture_seed: int = Field(ge=0)


class FabricSample(StrictModel):
    family: Literal["fabric"] = "fabric"
    base_color: RGB
    thread_period_m: Length
    contrast: Unit
    roughness: Unit
    texture_seed: int = Field(ge=0)


class GlassSample(StrictModel):
    family: Literal["glass"] = "glass"
    tint: RGB
    roughness: Unit
    ior: float = Field(ge=1.0, le=3.0)


MaterialSample = Annotated[
    DiffuseSample | MetalSample | WoodSample | ParquetSample | TilesSample | FabricSample | GlassSample,
    Field(discriminator="family")]


class SceneEnvironmentSample(StrictModel):
    """The scene's own environment, rotated and scaled."""

    family: Literal["scene"] = "scene"
    rotation_deg: float
    intensity: NonNegative


class SkyEnvironmentSample(StrictModel):
    family: Literal["sky"] = "sky"
    rotation_deg: float
    intensity: NonNegative
    zenith: RGB
    horizon: RGB
    ground: RGB
    sun_elevation_deg: float = Field(ge=-90.0, le=90.0)
    sun_azimuth_deg: float
    sun_radiance: NonNegative


class UniformEnvironmentSample(StrictModel):
    family: Literal["uniform"] = "uniform"
    rotation_deg: float
    intensity: NonNegative
    color: RGB


EnvironmentSample = Annotated[SceneEnvironmentSample | SkyEnvironmentSample | UniformEnvironmentSample,
                              Field(discriminator="family")]


class TransformSample(StrictModel):
    """Rotation about world Y through the prim's origin (degrees), then translation (metres)."""

    rotate_deg: float
    translate: Vec3


class LightSample(StrictModel):
    """Emission multiplied by ``scale`` and per channel by ``tint`` (a blackbody colour of
    ``temperature_k`` kelvin, or white)."""

    scale: NonNegative
    tint: Color = [1.0, 1.0, 1.0]
    temperature_k: float | None = None


class Perturbation(StrictModel):
    index: int = Field(ge=0)
    seed: int = Field(ge=0, description="render seed derived from the space's seed and index")
    attempt: int = Field(0, ge=0, description="pruning attempt that produced this sample")
    camera: CameraSample
    materials: dict[str, MaterialSample] = Field(default_factory=dict)
    environment: EnvironmentSample | None = None
    transforms: dict[str, TransformSample] = Field(default_factory=dict)
    lights: dict[str, LightSample] = Field(default_factory=dict)


RejectionReason = Literal["too_close", "inside_geometry", "hotspot_occluded", "flat_surface",
                          "too_dark", "blown_out"]
REJECTION_REASONS: tuple[str, ...] = RejectionReason.__args__


class PruningRecord(StrictModel):
    """How the accepted perturbation of one item was found: ``attempts`` samples were tried,
    ``rejections`` counts the rejected ones by reason, ``measures`` holds the accepted sample's
    check values (metres, fractions in [0, 1], linear luminance)."""

    index: int = Field(ge=0)
    attempts: int = Field(ge=1)
    rejections: dict[RejectionReason, int] = Field(default_factory=dict)
    measures: dict[str, float] = Field(default_factory=dict)
