"""Perturbation space: the per-scene space that dataset items are sampled from.

Units: metres and Mitsuba world axes (Y up) for positions, degrees for angles, linear RGB in
[0, 1] for colours, kelvin for colour temperatures. Texture periods of the material families are
in UV units, which are metres for the built-in scenes and for generated (box-projected) UVs."""
from __future__ import annotations

import os
from pathlib import Path
from typing import Annotated, Literal, get_args

from pydantic import Field, field_validator, model_validator

from schemas.base import StrictModel

#: Largest coordinate, translation and length a space may give (metres): 100 km. Scenes are
#: rooms to city blocks; beyond this single-precision rendering breaks down (a camera box at
#: 1e30 m validated, then failed in pruning).
MAX_DISTANCE_M = 1e5
#: Largest factor a light's or the environment's emission may be scaled by.
MAX_INTENSITY_SCALE = 1e4
#: Largest sun radiance of the procedural sky (linear RGB units).
MAX_SUN_RADIANCE = 1e6
Coordinate = Annotated[float, Field(ge=-MAX_DISTANCE_M, le=MAX_DISTANCE_M)]
Vec3 = Annotated[list[Coordinate], Field(min_length=3, max_length=3)]
RGB = Annotated[list[Annotated[float, Field(ge=0.0, le=1.0)]], Field(min_length=3, max_length=3)]
Weight = Annotated[float, Field(gt=0.0, description="relative probability of this choice")]
#: File suffixes of USD scenes (anything else is a built-in scene name).
USD_SUFFIXES = (".usd", ".usda", ".usdc", ".usdz")
PrimPath = Annotated[str, Field(pattern=r"^/[^\s]*$", description="absolute USD prim path")]
#: Closest a camera may be to the hotspot it looks at (metres).
MIN_VIEW_DISTANCE_M = 1e-3
#: Most samples pruning may try per item (each renders a small preview).
MAX_ATTEMPTS = 10_000


class Range(StrictModel):
    """Closed interval [min, max], sampled uniformly."""

    min: float
    max: float

    @model_validator(mode="after")
    def _ordered(self) -> Range:
        if self.min > self.max:
            raise ValueError(f"min ({self.min}) must be <= max ({self.max}); swap them")
        return self


def _range(lo: float, hi: float) -> Range:
    return Range(min=lo, max=hi)


class PositiveRange(Range):
    """Interval of strictly positive lengths in metres, at most ``MAX_DISTANCE_M``."""

    @model_validator(mode="after")
    def _positive(self) -> PositiveRange:
        if self.min <= 0.0:
            raise ValueError(f"min ({self.min}) must be > 0")
        if self.max > MAX_DISTANCE_M:
            raise ValueError(f"max ({self.max:g}) must be <= {MAX_DISTANCE_M:g} m")
        return self


def _scale_range(v: Range, what: str, limit: float = MAX_INTENSITY_SCALE) -> Range:
    """``v`` when it lies in [0, ``limit``]; ValueError naming ``what`` otherwise."""
    if v.min < 0.0 or v.max > limit:
        raise ValueError(f"{what} must lie inside [0, {limit:g}] (got [{v.min:g}, {v.max:g}])")
    return v


class UnitRange(Range):
    """Interval inside [0, 1] (roughness, fractions)."""

    @model_validator(mode="after")
    def _unit(self) -> UnitRange:
        if self.min < 0.0 or self.max > 1.0:
            raise ValueError(f"[{self.min}, {self.max}] must lie inside [0, 1]")
        return self


class FovRange(Range):
    """Horizontal field of view in degrees, inside (0, 180)."""

    @model_validator(mode="after")
    def _in_bounds(self) -> FovRange:
        if not (0.0 < self.min and self.max < 180.0):
            raise ValueError("field of view must lie inside (0, 180) degrees")
        return self


class AngleRange(Range):
    """Angle interval in degrees inside [-360, 360]."""

    @model_validator(mode="after")
    def _in_bounds(self) -> AngleRange:
        if self.min < -360.0 or self.max > 360.0:
            raise ValueError("angles must lie inside [-360, 360] degrees")
        return self


class Box(StrictModel):
    """Axis-aligned box of camera positions in metres, Y up."""

    min: Vec3
    max: Vec3
    weight: float = Field(1.0, gt=0.0, description="relative probability of choosing this box")

    @model_validator(mode="after")
    def _ordered(self) -> Box:
        for axis, lo, hi in zip("xyz", self.min, self.max):
            if lo > hi:
                raise ValueError(f"min.{axis} ({lo}) must be <= max.{axis} ({hi}): the box is inverted")
        return self

    def volume(self) -> float:
        """Volume in cubic metres."""
        return float((self.max[0] - self.min[0]) * (self.max[1] - self.min[1]) * (self.max[2] - self.min[2]))


class ColorRange(StrictModel):
    """RGB drawn uniformly per channel in [color_min, color_max]."""

    color_min: RGB
    color_max: RGB

    @model_validator(mode="after")
    def _ordered_colors(self) -> ColorRange:
        for c, lo, hi in zip("rgb", self.color_min, self.color_max):
            if lo > hi:
                raise ValueError(f"color_min.{c} ({lo}) must be <= color_max.{c} ({hi})")
        return self


# -- material families (one per ``family`` tag) -------------------------------------------------
class DiffuseFamily(ColorRange):
    """Diffuse colour: uniform base colour, roughness in range."""

    family: Literal["diffuse"] = "diffuse"
    weight: Weight = 1.0
    color_min: RGB = [0.05, 0.05, 0.05]
    color_max: RGB = [0.9, 0.9, 0.9]
    roughness: UnitRange = UnitRange(min=0.5, max=1.0)


class MetalFamily(ColorRange):
    """Rough conductor: base colour in range, metallic 1, roughness in range."""

    family: Literal["metal"] = "metal"
    weight: Weight = 1.0
    color_min: RGB = [0.5, 0.5, 0.5]
    color_max: RGB = [1.0, 1.0, 1.0]
    roughness: UnitRange = UnitRange(min=0.05, max=0.5)


class WoodFamily(ColorRange):
    """Wood grain: light wood colour in range, latewood darkened by ``dark`` (factor), growth rings
    ``ring_period_m`` apart, grain rotated by ``grain_angle_deg`` in the UV plane."""

    family: Literal["wood"] = "wood"
    weight: Weight = 1.0
    color_min: RGB = [0.35, 0.2, 0.08]
    color_max: RGB = [0.75, 0.5, 0.3]
    dark: UnitRange = UnitRange(min=0.45, max=0.75)
    ring_period_m: PositiveRange = PositiveRange(min=0.006, max=0.02)
    grain_angle_deg: AngleRange = AngleRange(min=0.0, max=180.0)
    roughness: UnitRange = UnitRange(min=0.3, max=0.7)


class ParquetFamily(ColorRange):
    """Parquet: staggered planks ``plank_width_m`` x ``plank_length_m`` with per-plank brightness
    variation (relative, 0 = none) and dark seams."""

    family: Literal["parquet"] = "parquet"
    weight: Weight = 1.0
    color_min: RGB = [0.3, 0.18, 0.08]
    color_max: RGB = [0.7, 0.48, 0.28]
    plank_width_m: PositiveRange = PositiveRange(min=0.08, max=0.16)
    plank_length_m: PositiveRange = PositiveRange(min=0.5, max=1.0)
    variation: UnitRange = UnitRange(min=0.05, max=0.3)
    roughness: UnitRange = UnitRange(min=0.2, max=0.6)


class TilesFamily(ColorRange):
    """Square tiles ``tile_size_m`` wide separated by grout lines ``grout_width_m`` wide; tiles
    glossy (``roughness``), grout rough (``grout_roughness``)."""

    family: Literal["tiles"] = "tiles"
    weight: Weight = 1.0
    color_min: RGB = [0.5, 0.5, 0.5]
    color_max: RGB = [0.95, 0.95, 0.95]
    grout_color_min: RGB = [0.2, 0.2, 0.2]
    grout_color_max: RGB = [0.6, 0.6, 0.6]
    tile_size_m: PositiveRange = PositiveRange(min=0.1, max=0.3)
    grout_width_m: PositiveRange = PositiveRange(min=0.002, max=0.008)
    variation: UnitRange = UnitRange(min=0.0, max=0.1)
    roughness: UnitRange = UnitRange(min=0.02, max=0.2)
    grout_roughness: UnitRange = UnitRange(min=0.7, max=1.0)


class FabricFamily(ColorRange):
    """Woven fabric: plain weave of threads ``thread_period_m`` apart, warp/weft brightness
    ``contrast`` (relative), very rough."""

    family: Literal["fabric"] = "fabric"
    weight: Weight = 1.0
    color_min: RGB = [0.05, 0.05, 0.05]
    color_max: RGB = [0.8, 0.8, 0.8]
    thread_period_m: PositiveRange = PositiveRange(min=0.001, max=0.004)
    contrast: UnitRange = UnitRange(min=0.1, max=0.4)
    roughness: UnitRange = UnitRange(min=0.8, max=1.0)


class GlassFamily(StrictModel):
    """Dielectric: transmission tint per channel in [tint_min, tint_max], roughness, index of
    refraction."""

    family: Literal["glass"] = "glass"
    weight: Weight = 1.0
    tint_min: RGB = [0.85, 0.85, 0.85]
    tint_max: RGB = [1.0, 1.0, 1.0]
    roughness: UnitRange = UnitRange(min=0.0, max=0.1)
    ior: Range = _range(1.45, 1.6)

    @field_validator("ior")
    @classmethod
    def _ior(cls, v: Range) -> Range:
        if v.min < 1.0 or v.max > 3.0:
            raise ValueError("ior must lie inside [1, 3]")
        return v


MaterialFamily = Annotated[
    DiffuseFamily | MetalFamily | WoodFamily | ParquetFamily | TilesFamily | FabricFamily | GlassFamily,
    Field(discriminator="family")]
MATERIAL_FAMILIES = ("diffuse", "metal", "wood", "parquet", "tiles", "fabric", "glass")


class MaterialSlot(StrictModel):
    """Weighted choice of material families for one material slot of the scene."""

    choices: list[MaterialFamily] = Field(min_length=1)


# -- environment --------------------------------------------------------------------------------
class SkyEnvironment(StrictModel):
    """Procedural clear sky (equirectangular): zenith-to-horizon gradient, a darker ground and a
    sun glow with a disk at (``sun_elevation_deg``, ``sun_azimuth_deg``; azimuth 0 = +Z, 90 = +X)
    whose radiance is ``sun_radiance`` (0: no sun in the map)."""

    family: Literal["sky"] = "sky"
    weight: Weight = 1.0
    zenith_min: RGB = [0.1, 0.2, 0.5]
    zenith_max: RGB = [0.25, 0.4, 0.8]
    horizon_min: RGB = [0.5, 0.55, 0.6]
    horizon_max: RGB = [0.9, 0.9, 0.95]
    ground_min: RGB = [0.1, 0.09, 0.08]
    ground_max: RGB = [0.3, 0.27, 0.25]
    sun_elevation_deg: Range = _range(10.0, 60.0)
    sun_azimuth_deg: AngleRange = AngleRange(min=0.0, max=360.0)
    sun_radiance: Range = _range(0.0, 200.0)

    @field_validator("sun_elevation_deg")
    @classmethod
    def _elevation(cls, v: Range) -> Range:
        if v.min < -90.0 or v.max > 90.0:
            raise ValueError("sun elevation must lie inside [-90, 90] degrees")
        return v

    @field_validator("sun_radiance")
    @classmethod
    def _radiance(cls, v: Range) -> Range:
        return _scale_range(v, "sun radiance", MAX_SUN_RADIANCE)


class UniformEnvironment(ColorRange):
    """Constant environment radiance of a colour in range."""

    family: Literal["uniform"] = "uniform"
    weight: Weight = 1.0
    color_min: RGB = [0.5, 0.5, 0.5]
    color_max: RGB = [1.0, 1.0, 1.0]


EnvironmentFamily = Annotated[SkyEnvironment | UniformEnvironment, Field(discriminator="family")]


class EnvironmentSpace(StrictModel):
    """The scene's environment (a DomeLight): replaced by one of ``choices`` (by weight) or kept
    when ``choices`` is empty, rotated about the up axis and scaled by ``intensity``."""

    choices: list[EnvironmentFamily] = Field(default_factory=list)
    rotation_deg: AngleRange = AngleRange(min=0.0, max=0.0)
    intensity: Range = _range(1.0, 1.0)

    @field_validator("intensity")
    @classmethod
    def _intensity(cls, v: Range) -> Range:
        return _scale_range(v, "intensity")


# -- prims and lights ---------------------------------------------------------------------------
class PrimTransform(StrictModel):
    """Rigid motion of a prim's subtree: rotation about the world up axis (Y) through the prim's
    origin, then a translation drawn per axis in [translate_min, translate_max] (metres)."""

    rotate_deg: AngleRange = AngleRange(min=0.0, max=0.0)
    translate_min: Vec3 = [0.0, 0.0, 0.0]
    translate_max: Vec3 = [0.0, 0.0, 0.0]

    @model_validator(mode="after")
    def _ordered(self) -> PrimTransform:
        for axis, lo, hi in zip("xyz", self.translate_min, self.translate_max):
            if lo > hi:
                raise ValueError(f"translate_min.{axis} ({lo}) must be <= translate_max.{axis} ({hi})")
        return self


class LightVariation(StrictModel):
    """A light's emission scaled by a factor in ``intensity_scale`` and, when ``temperature_k`` is
    set, tinted by a blackbody colour (luminance 1) of a temperature in that range."""

    intensity_scale: Range = _range(1.0, 1.0)
    temperature_k: Range | None = None

    @field_validator("intensity_scale")
    @classmethod
    def _scale(cls, v: Range) -> Range:
        return _scale_range(v, "intensity_scale")

    @field_validator("temperature_k")
    @classmethod
    def _temperature(cls, v: Range | None) -> Range | None:
        if v is not None and (v.min < 1000.0 or v.max > 40000.0):
            raise ValueError("colour temperature must lie inside [1000, 40000] K")
        return v


# -- stage options and pruning ------------------------------------------------------------------
class StageOptions(StrictModel):
    """How the USD stage is opened and converted: variant selections (prim path -> variant set ->
    variant), the time code to read time samples (and skinning) at (default: the stage's start,
    else the earliest sample), the camera prim (default: the first camera), the purposes rendered
    besides ``default``, the subdivision level of catmullClark / loop meshes (0: the control cage,
    with a warning) and the face budget above which a mesh is refined less (or not at all), and
    the largest texture side kept (larger textures are downsampled; memory)."""

    variants: dict[PrimPath, dict[str, str]] = Field(default_factory=dict)
    time_code: float | None = None
    camera: PrimPath | None = None
    purposes: list[Literal["render", "proxy", "guide"]] = Field(
        default_factory=lambda: ["render"], description="purposes rendered besides 'default'")
    subdivision_level: int = Field(1, ge=0, le=4, description="refinement level of subdivision surfaces")
    subdivision_max_faces: int = Field(
        1_000_000, ge=1, description="most faces one refined mesh may have (its level is lowered to fit)")
    max_texture_size: int = Field(1024, ge=16, le=16384, description="longest texture side kept (pixels); "
                                  "larger textures are downsampled on load")


class PruningSpec(StrictModel):
    """Rejection of unusable perturbations (``pipeline.render.pruning``); a check whose threshold
    is null is off. The preview is ``preview_size`` pixels wide at ``preview_spp``."""

    max_attempts: int = Field(16, ge=1, le=MAX_ATTEMPTS, description="samples tried per item before failing")
    min_distance_m: float | None = Field(0.1, ge=0.0, le=MAX_DISTANCE_M, description="closest geometry to the camera")
    probe_rays: int = Field(64, ge=8, le=4096, description="rays cast around the camera")
    hotspot_radius_m: float | None = Field(
        0.25, gt=0.0, le=MAX_DISTANCE_M, description="the first hit towards the hotspot must lie this close to it")
    max_flat_fraction: float | None = Field(
        0.85, gt=0.0, le=1.0, description="largest share of the view one plane may cover")
    min_mean_luminance: float | None = Field(0.002, ge=0.0, description="darker previews are rejected")
    max_blown_fraction: float | None = Field(
        0.5, ge=0.0, le=1.0, description="largest share of preview pixels with luminance >= 1")
    preview_size: int = Field(24, ge=4, le=256)
    preview_spp: int = Field(4, ge=1, le=256)


def _cross(a: list[float], b: list[float]) -> list[float]:
    return [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]]


#: The built-in scenes (``pipeline.scenes.library``; a test keeps the two equal): offered as a
#: list in forms, beside a free path.
BuiltinScene = Literal["living_room", "bathroom", "kitchen", "courtyard", "glass_still_life", "reading_room"]


class PerturbationSpace(StrictModel):
    """Everything that varies between dataset items of one scene. Sampling is a pure function
    of (space, seed, index): see ``pipeline.perturb.sampling``."""

    kind: Literal["perturbation_space"] = "perturbation_space"
    scene: BuiltinScene | Annotated[str, Field(min_length=1)] = Field(
        description="built-in scene name or path to a .usd/.usda/.usdc/.usdz file (relative: to the space file's "
                    "folder)")
    scene_root: str | None = Field(
        None, description="folder every layer and asset of the scene must lie under (relative: to the space "
        "file's folder); default: the scene file's folder")
    stage: StageOptions = StageOptions()
    hotspots: list[Vec3] = Field(min_length=1, description="look-at targets, one chosen uniformly")
    camera_boxes: list[Box] = Field(min_length=1, description="camera position boxes")
    box_choice: Literal["weight", "volume"] = Field(
        "weight", description="pick a box by weight, or by weight x volume")
    fov_deg: FovRange = FovRange(min=40.0, max=60.0)
    roll_deg: AngleRange = Field(AngleRange(min=0.0, max=0.0),
                                 description="rotation of the up vector about the view direction")
    up: Vec3 = [0.0, 1.0, 0.0]
    materials: dict[str, MaterialSlot] = Field(
        default_factory=dict, description="material slot (USD material name) -> families")
    environment: EnvironmentSpace | None = None
    transforms: dict[PrimPath, PrimTransform] = Field(default_factory=dict)
    lights: dict[PrimPath, LightVariation] = Field(default_factory=dict)
    pruning: PruningSpec = PruningSpec()
    seed: int = Field(0, ge=0)

    @field_validator("scene")
    @classmethod
    def _scene_kind(cls, v: str) -> str:
        if v not in get_args(BuiltinScene) and Path(v).suffix.lower() not in USD_SUFFIXES:
            raise ValueError(f"{v!r} is neither a built-in scene ({', '.join(get_args(BuiltinScene))}) nor a USD file "
                             f"({'/'.join(USD_SUFFIXES)}); give one of those")
        return v

    @field_validator("up")
    @classmethod
    def _up(cls, v: list[float]) -> list[float]:
        if sum(c * c for c in v) < 1e-12:
            raise ValueError("up must be a non-zero vector")
        return v

    @model_validator(mode="after")
    def _views(self) -> PerturbationSpace:
        """No box whose every camera sits at a hotspot, or sees it straight along ``up``."""
        up2 = sum(c * c for c in self.up)
        for j, box in enumerate(self.camera_boxes):
            corners = [[(box.min, box.max)[k >> a & 1][a] for a in range(3)] for k in range(8)]
            for i, hotspot in enumerate(self.hotspots):
                ds = [[h - c for h, c in zip(hotspot, corner)] for corner in corners]
                if all(sum(c * c for c in d) < MIN_VIEW_DISTANCE_M**2 for d in ds):
                    raise ValueError(f"every camera of camera_boxes.{j} is within {MIN_VIEW_DISTANCE_M} m of "
                                     f"hotspots.{i}: it has no view direction; move the box or the hotspot")
                if all(sum(c * c for c in _cross(d, self.up)) <= 1e-12 * sum(c * c for c in d) * up2 for d in ds):
                    raise ValueError(f"every camera of camera_boxes.{j} sees hotspots.{i} straight along up "
                                     f"{self.up}: its roll is undefined; widen or move the box, or change up")
        return self

    def anchored(self, folder: str | Path) -> PerturbationSpace:
        """This space with a relative USD-file ``scene`` and a relative ``scene_root`` made
        absolute against ``folder`` (the space file's folder; ``schemas.io.load`` calls this)."""
        def absolute(value: str) -> str:
            path = Path(value).expanduser()
            return os.path.normpath(path if path.is_absolute() else Path(folder).absolute() / path)

        scene = absolute(self.scene) if Path(self.scene).suffix.lower() in USD_SUFFIXES else self.scene
        root = None if self.scene_root is None else absolute(self.scene_root)
        return self.model_copy(update={"scene": scene, "scene_root": root})

    @model_validator(mode="after")
    def _volumes(self) -> PerturbationSpace:
        if self.box_choice == "volume":
            flat = [i for i, b in enumerate(self.camera_boxes) if b.volume() <= 0.0]
            if flat:
                raise ValueError(f"box_choice 'volume' needs boxes of positive volume; camera_boxes "
                                 f"{flat} are flat (use box_choice 'weight')")
        return self
