"""Plain-data result of a USD -> Mitsuba conversion (numpy arrays, dataclasses and dicts, no
Mitsuba objects, so it pickles and can be built into any number of independent scenes).
World space is Mitsuba's: metres, Y up, 4x4 matrices for column vectors."""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from schemas.perturbation import CameraSample

RGBTuple = tuple[float, float, float]


@dataclass(frozen=True)
class TextureRef:
    """An image file inside the scene root (a plain path, or ``package.usdz[inner/path]``). The
    value read has one component per letter of ``channels`` (each of 'r', 'g', 'b', 'a': 'rgb',
    'rrr', 'a', ...): ``scale[k] * texel[channels[k]] + bias[k]``; ``color_space`` is
    UsdUVTexture's sourceColorSpace ('auto': sRGB for 8-bit images with 3 or 4 channels, else
    raw); ``uv_transform`` a 3x3 row-major affine map applied to Mitsuba UVs before the lookup.
    Slot textures always repeat (procedural families tile)."""

    path: str
    channels: str = "rgb"
    color_space: str = "auto"
    scale: tuple[float, ...] = (1.0, 1.0, 1.0)
    bias: tuple[float, ...] = (0.0, 0.0, 0.0)
    uv_transform: tuple[float, ...] = (1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0)
    max_size: int = 1024


@dataclass(frozen=True)
class PrimvarColor:
    """A base colour read per vertex from the mesh primvar ``name`` (a UsdPrimvarReader or
    displayColor), times ``scale``; meshes without it use ``fallback`` (linear RGB)."""

    name: str
    fallback: RGBTuple = (0.18, 0.18, 0.18)
    scale: RGBTuple = (1.0, 1.0, 1.0)


@dataclass(frozen=True)
class SlotMaterial:
    """One material slot as a principled BSDF: linear base colour (a constant, a texture or a
    per-vertex primvar), roughness and metallic (constants or textures), transmission
    ``spec_trans`` with index of refraction ``eta``, clearcoat, an optional tangent-space normal
    map, ``opacity`` (1: opaque; a texture or a constant below 1 with ``opacity_threshold`` > 0
    makes a cut-out mask: texels below the threshold are holes, a threshold of 0 blends) and
    emitted radiance (W m^-2 sr^-1 per channel, a constant or a texture; meshes of the slot
    become area emitters, not inside shape groups). ``two_sided`` when a doubleSided gprim uses
    it; ``source`` says what it came from."""

    base_color: RGBTuple | TextureRef | PrimvarColor
    roughness: float | TextureRef
    metallic: float | TextureRef
    spec_trans: float = 0.0
    eta: float = 1.5
    clearcoat: float = 0.0
    clearcoat_gloss: float = 1.0
    normal_map: TextureRef | None = None
    opacity: float | TextureRef = 1.0
    opacity_threshold: float = 0.0
    emission: RGBTuple | TextureRef | None = None
    two_sided: bool = False
    source: str = "UsdPreviewSurface"

    def masked(self) -> bool:
        """True when the slot renders through a cut-out / blend mask."""
        return isinstance(self.opacity, TextureRef) or (self.opacity_threshold > 0.0 and self.opacity < 1.0)


@dataclass(frozen=True, eq=False)
class MeshData:
    """Triangle mesh bound to one material slot, in Mitsuba world space (or, inside a
    ``ShapeGroupData``, in the group's space). ``positions`` (V, 3) float32 metres, ``faces``
    (F, 3) uint32 counter-clockwise = front, ``normals`` (V, 3) float32 unit or None (flat),
    ``uvs`` (V, 2) float32 (Mitsuba convention: v down) or None, ``colors`` (V, 3) float32 linear
    RGB (the slot's ``PrimvarColor``) or None."""

    slot: str
    positions: np.ndarray
    faces: np.ndarray
    normals: np.ndarray | None = None
    uvs: np.ndarray | None = None
    colors: np.ndarray | None = None


@dataclass(frozen=True, eq=False)
class ShapeGroupData:
    """Prototype geometry shared by instances (a Mitsuba ``shapegroup``)."""

    meshes: dict[str, MeshData]


@dataclass(frozen=True, eq=False)
class InstancesData:
    """Instances of the shape group ``group``: ``to_worlds`` (N, 4, 4) group -> world."""

    group: str
    to_worlds: np.ndarray


@dataclass(frozen=True, eq=False)
class EnvironmentData:
    """Environment (DomeLight): an equirectangular ``texture`` (OpenEXR/USD lat-long layout) or a
    constant, times ``color`` and ``scale``; ``to_world`` rotates the map (4, 4)."""

    texture: TextureRef | None
    color: RGBTuple
    scale: float
    to_world: np.ndarray


@dataclass(frozen=True)
class SceneCamera:
    """A camera: position and look-at target in metres, horizontal fov in degrees, film aspect
    width/height (horizontalAperture / verticalAperture)."""

    origin: tuple[float, float, float]
    target: tuple[float, float, float]
    up: tuple[float, float, float]
    fov_deg: float
    aspect: float

    def sample(self) -> CameraSample:
        """The camera as a perturbation ``CameraSample``."""
        return CameraSample(origin=list(self.origin), target=list(self.target),
                            up=list(self.up), fov_deg=self.fov_deg)


Entry = SlotMaterial | MeshData | ShapeGroupData | InstancesData | EnvironmentData | dict


@dataclass
class ConvertedScene:
    """A converted stage. ``scene_dict`` holds, in this order, one ``SlotMaterial`` per material
    slot (keyed by the slot name), shape groups, then shapes (``MeshData``, ``InstancesData``,
    emitter shape dicts), emitter dicts and at most one ``EnvironmentData``; matrices are 4x4
    numpy arrays. No sensor, no integrator.

    ``sources`` maps each non-slot key to the USD prim it came from, ``pivots`` each converted
    Xformable prim to its world origin (metres), ``cameras`` lists the stage's cameras (``camera``
    is the one used, None when there is none), ``unsupported`` maps skipped prims to their type
    and ``counts`` counts converted prims by type. ``meters_per_unit`` and ``up_axis`` are the
    stage's (geometry is already converted to metres, Y up). ``variant_sets`` lists every variant
    set of the composed stage (prim -> set -> {"choices": [...], "selected": name}) and
    ``stage_record`` the stage options as resolved (JSON-ready: scene, scene_root, variants
    selected, camera, time_code, purposes, subdivision, default_sky)."""

    scene_dict: dict[str, Entry]
    camera: SceneCamera | None
    slots: list[str]
    warnings: list[str] = field(default_factory=list)
    meters_per_unit: float = 1.0
    up_axis: str = "Y"
    sources: dict[str, str] = field(default_factory=dict)
    pivots: dict[str, tuple[float, float, float]] = field(default_factory=dict)
    cameras: list[str] = field(default_factory=list)
    unsupported: dict[str, str] = field(default_factory=dict)
    counts: dict[str, int] = field(default_factory=dict)
    variant_sets: dict[str, dict[str, dict]] = field(default_factory=dict)
    stage_record: dict = field(default_factory=dict)

    def keys_under(self, prim: str) -> list[str]:
        """Scene-dict keys converted from ``prim`` or its descendants."""
        return [k for k, src in self.sources.items() if src == prim or src.startswith(prim.rstrip("/") + "/")]

    def movable(self, prim: str) -> bool:
        """True when ``prim`` is a converted prim with geometry or lights (outside instances)."""
        return prim in self.pivots and bool(self.keys_under(prim))

    def light_keys(self) -> dict[str, str]:
        """Light prim path -> scene-dict key of its emitter (environment included)."""
        return {src: k for k, src in self.sources.items()
                if isinstance(self.scene_dict[k], (dict, EnvironmentData))}

    def has_lights(self) -> bool:
        """True when the scene is lit: lights, an environment or meshes of constant emission
        (textured emission, such as screens and signs, is not taken to light a scene)."""
        return bool(self.light_keys()) or any(
            isinstance(v, MeshData) and isinstance(self.scene_dict[v.slot].emission, tuple)
            for v in self.scene_dict.values())

    def environment_key(self) -> str | None:
        """Key of the ``EnvironmentData`` entry, or None."""
        return next((k for k, v in self.scene_dict.items() if isinstance(v, EnvironmentData)), None)
