"""USD materials -> ``SlotMaterial`` (a Mitsuba principled BSDF).

UsdPreviewSurface: diffuseColor, roughness and metallic as constants or UsdUVTexture lookups
(file, st primvar via UsdPrimvarReader_float2, UsdTransform2d, scale, bias,
sourceColorSpace; every wrap mode renders as repeat), a textured ``normal`` as a normal map,
clearcoat / clearcoatRoughness,
emissiveColor (constant), and ``opacity`` < 1 approximated as a dielectric of index ``ior``
(spec_trans = 1 - opacity). Approximated with a warning: cutout opacity (opacityThreshold > 0,
rendered opaque), the specular workflow (metallic 0), displacement (ignored).

MaterialX surfaces (usd-core reads them only when authored as UsdShade prims; referenced .mtlx
files are not loaded): ND_standard_surface, ND_open_pbr_surface and ND_UsdPreviewSurface map
their constant base colour, metalness, roughness, transmission, IOR, coat and emission onto the
principled parameters, with a warning. Anything else yields None (the caller falls back to the
mesh's displayColor or a neutral grey)."""
from __future__ import annotations

import math

import numpy as np
from pxr import Sdf, Usd, UsdShade

from pipeline.scenes.converted import SlotMaterial, TextureRef

GREY = (0.18, 0.18, 0.18)
#: UsdPreviewSurface fallbacks of the inputs that are converted.
PREVIEW_DEFAULTS: dict[str, tuple[float, ...] | float] = {
    "diffuseColor": GREY, "metallic": 0.0, "roughness": 0.5, "opacity": 1.0, "ior": 1.5,
    "clearcoat": 0.0, "clearcoatRoughness": 0.01, "emissiveColor": (0.0, 0.0, 0.0),
    "opacityThreshold": 0.0, "useSpecularWorkflow": 0, "displacement": 0.0}
_CHANNELS = {"rgb": "rgb", "r": "r", "g": "g", "b": "b", "a": "a"}
#: MaterialX node id -> {principled parameter: (input name, weight input or None, fallback)}.
_MTLX: dict[str, dict[str, tuple[str, str | None, float | tuple]]] = {
    "ND_standard_surface_surfaceshader": {
        "base_color": ("base_color", "base", (0.8, 0.8, 0.8)), "metallic": ("metalness", None, 0.0),
        "roughness": ("specular_roughness", None, 0.2), "spec_trans": ("transmission", None, 0.0),
        "eta": ("specular_IOR", None, 1.5), "clearcoat": ("coat", None, 0.0),
        "coat_roughness": ("coat_roughness", None, 0.1),
        "emission": ("emission_color", "emission", (0.0, 0.0, 0.0))},
    "ND_open_pbr_surface_surfaceshader": {
        "base_color": ("base_color", "base_weight", (0.8, 0.8, 0.8)),
        "metallic": ("base_metalness", None, 0.0), "roughness": ("specular_roughness", None, 0.3),
        "spec_trans": ("transmission_weight", None, 0.0), "eta": ("specular_ior", None, 1.5),
        "clearcoat": ("coat_weight", None, 0.0), "coat_roughness": ("coat_roughness", None, 0.0),
        "emission": ("emission_color", "emission_luminance", (1.0, 1.0, 1.0))},
}


def default_material(color=GREY, source: str = "default") -> SlotMaterial:
    """A diffuse principled slot of ``color`` (linear RGB)."""
    return SlotMaterial(base_color=tuple(float(c) for c in color), roughness=0.5, metallic=0.0,
                        source=source)


def _producer(shader: UsdShade.Shader, name: str):
    """The attribute that produces input ``name`` (following node-graph interface connections):
    an input with a value, a shader output, or None when the input is not authored."""
    inp = shader.GetInput(name)
    if not inp:
        return None
    attrs = inp.GetValueProducingAttributes()
    return attrs[0] if attrs else None


def _is_output(attr) -> bool:
    return UsdShade.Utils.GetType(attr.GetName()) == UsdShade.AttributeType.Output


class _Reader:
    """Reads the inputs of one surface shader, collecting warnings."""

    def __init__(self, shader: UsdShade.Shader, label: str, time: Usd.TimeCode, warnings: list[str]):
        self.shader, self.label, self.time, self.warnings = shader, label, time, warnings
        self.uv_name: str | None = None

    def value(self, name: str, default):
        """Constant value of an input (textures are warned about and give ``default``)."""
        attr = _producer(self.shader, name)
        if attr is None:
            return default
        if _is_output(attr):
            self.warnings.append(f"{self.label}: input {name} is connected to {attr.GetPath()}, "
                                 "which is not supported here; its fallback value is used")
            return default
        value = attr.Get(self.time)
        return default if value is None else value

    def value_or_texture(self, name: str, default):
        """Constant value, or a ``TextureRef`` when the input reads a UsdUVTexture."""
        attr = _producer(self.shader, name)
        if attr is None or not _is_output(attr):
            return self.value(name, default)
        texture = self._texture(attr, name)
        return default if texture is None else texture

    def _texture(self, output, name: str) -> TextureRef | None:
        node = UsdShade.Shader(output.GetPrim())
        out_name = UsdShade.Utils.GetBaseNameAndType(output.GetName())[0]
        node_id = node.GetIdAttr().Get()
        if node_id != "UsdUVTexture" or out_name not in _CHANNELS:
            self.warnings.append(f"{self.label}: input {name} reads {output.GetPath()} ({node_id}), "
                                 "which is not a UsdUVTexture output; its fallback value is used")
            return None
        file_attr = _producer(node, "file")
        asset = file_attr.Get(self.time) if file_attr is not None else None
        if not isinstance(asset, Sdf.AssetPath) or not asset.path:
            self.warnings.append(f"{self.label}: texture {node.GetPath()} has no file; fallback used")
            return None
        if "<UDIM>" in asset.path:
            self.warnings.append(f"{self.label}: UDIM texture {asset.path} is not supported; "
                                 "fallback used")
            return None
        if not asset.resolvedPath:
            self.warnings.append(f"{self.label}: texture file {asset.path!r} of {node.GetPath()} "
                                 "not found; fallback used")
            return None
        wrap = str(self._node_value(node, "wrapS", "useMetadata"))
        if wrap not in ("repeat", "useMetadata"):
            self.warnings.append(f"{self.label}: texture {node.GetPath()} wrapS {wrap} rendered "
                                 "as repeat")
        return TextureRef(
            path=asset.resolvedPath, channels=_CHANNELS[out_name],
            color_space=str(self._node_value(node, "sourceColorSpace", "auto")),
            scale=tuple(float(v) for v in self._node_value(node, "scale", (1.0, 1.0, 1.0, 1.0))),
            bias=tuple(float(v) for v in self._node_value(node, "bias", (0.0, 0.0, 0.0, 0.0))),
            uv_transform=self._uv_chain(node))

    def _node_value(self, node: UsdShade.Shader, name: str, default):
        attr = _producer(node, name)
        value = attr.Get(self.time) if attr is not None and not _is_output(attr) else None
        return default if value is None else value

    def _uv_chain(self, node: UsdShade.Shader) -> tuple[float, ...]:
        """Follow ``st`` through an optional UsdTransform2d to a UsdPrimvarReader_float2; record
        its primvar name and return the Mitsuba-UV affine map (3x3 row-major)."""
        matrix = np.eye(3)
        attr = _producer(node, "st")
        if attr is not None and _is_output(attr):
            source = UsdShade.Shader(attr.GetPrim())
            if source.GetIdAttr().Get() == "UsdTransform2d":
                scale = np.asarray(self._node_value(source, "scale", (1.0, 1.0)), dtype=float)
                angle = math.radians(float(self._node_value(source, "rotation", 0.0)))
                shift = np.asarray(self._node_value(source, "translation", (0.0, 0.0)), dtype=float)
                c, s = math.cos(angle), math.sin(angle)
                usd = np.array([[c * scale[0], -s * scale[1], shift[0]],
                                [s * scale[0], c * scale[1], shift[1]], [0.0, 0.0, 1.0]])
                flip = np.array([[1.0, 0.0, 0.0], [0.0, -1.0, 1.0], [0.0, 0.0, 1.0]])  # (s, 1 - t)
                matrix = flip @ usd @ flip
                attr = _producer(source, "in")
                source = UsdShade.Shader(attr.GetPrim()) if attr is not None and _is_output(attr) else None
            if source is not None and source.GetIdAttr().Get() == "UsdPrimvarReader_float2":
                self.uv_name = str(self._node_value(source, "varname", "st"))
        return tuple(float(v) for v in matrix.ravel())


def _clip(value, name: str, label: str, warnings: list[str]):
    """Constants clipped to [0, 1] (with a warning); textures pass through."""
    if isinstance(value, TextureRef):
        return value
    arr = np.asarray(value, dtype=float)
    clipped = np.clip(arr, 0.0, 1.0)
    if not np.array_equal(clipped, arr):
        warnings.append(f"{label}: {name} = {arr.tolist()} clipped to [0, 1]")
    return tuple(float(c) for c in clipped) if clipped.ndim else float(clipped)


def _preview_surface(r: _Reader) -> SlotMaterial:
    label, warnings = r.label, r.warnings
    base = _clip(r.value_or_texture("diffuseColor", GREY), "diffuseColor", label, warnings)
    rough = _clip(r.value_or_texture("roughness", 0.5), "roughness", label, warnings)
    metal = _clip(r.value_or_texture("metallic", 0.0), "metallic", label, warnings)
    if int(r.value("useSpecularWorkflow", 0)):
        warnings.append(f"{label}: specular workflow approximated as metallic 0 (specularColor ignored)")
        metal = 0.0
    opacity = float(r.value("opacity", 1.0))
    spec_trans = 0.0
    if float(r.value("opacityThreshold", 0.0)) > 0.0:
        if opacity < 1.0:
            warnings.append(f"{label}: cutout opacity (opacityThreshold > 0) is rendered opaque")
    elif opacity < 1.0:
        spec_trans = 1.0 - min(max(opacity, 0.0), 1.0)
    if float(r.value("displacement", 0.0)) != 0.0:
        warnings.append(f"{label}: displacement ignored")
    emissive = np.asarray(r.value("emissiveColor", (0.0, 0.0, 0.0)), dtype=float)
    normal = r.value_or_texture("normal", (0.0, 0.0, 1.0))
    if not isinstance(normal, TextureRef) and not np.allclose(normal, (0.0, 0.0, 1.0)):
        warnings.append(f"{label}: constant normal {list(normal)} ignored")
    return SlotMaterial(
        base_color=base, roughness=rough, metallic=metal, spec_trans=spec_trans,
        eta=float(np.clip(r.value("ior", 1.5), 1.01, 3.0)), clearcoat=float(np.clip(r.value("clearcoat", 0.0), 0, 1)),
        clearcoat_gloss=float(np.clip(1.0 - r.value("clearcoatRoughness", 0.01), 0, 1)),
        normal_map=normal if isinstance(normal, TextureRef) else None,
        emission=tuple(float(c) for c in emissive) if emissive.any() else None)


def _materialx(r: _Reader, node_id: str) -> SlotMaterial:
    table = _MTLX[node_id]

    def get(key: str):
        name, weight, fallback = table[key]
        value = np.asarray(r.value(name, fallback), dtype=float)
        return value * float(r.value(weight, 1.0)) if weight else value

    r.warnings.append(f"{r.label}: MaterialX {node_id} approximated by a principled BSDF "
                      "(constant inputs only)")
    emission = get("emission")
    return SlotMaterial(
        base_color=_clip(get("base_color"), "base_color", r.label, r.warnings),
        roughness=float(np.clip(get("roughness"), 0, 1)), metallic=float(np.clip(get("metallic"), 0, 1)),
        spec_trans=float(np.clip(get("spec_trans"), 0, 1)), eta=float(np.clip(get("eta"), 1.01, 3.0)),
        clearcoat=float(np.clip(get("clearcoat"), 0, 1)),
        clearcoat_gloss=float(np.clip(1.0 - get("coat_roughness"), 0, 1)),
        emission=tuple(float(c) for c in emission) if emission.any() else None,
        source=f"MaterialX {node_id}")


def convert_material(material: UsdShade.Material, time: Usd.TimeCode,
                     warnings: list[str]) -> tuple[SlotMaterial | None, str | None]:
    """(slot, UV primvar name its textures read or None). The slot is None when the material
    has no surface this module understands (a warning says so)."""
    label = f"material {material.GetPath()}"
    shader = material.ComputeSurfaceSource()[0]
    node_id = shader.GetIdAttr().Get() if shader else None
    if node_id not in ("UsdPreviewSurface", "ND_UsdPreviewSurface_surfaceshader"):
        mtlx = material.ComputeSurfaceSource("mtlx")[0]
        if mtlx and mtlx.GetIdAttr().Get() in _MTLX:
            return _materialx(_Reader(mtlx, label, time, warnings), mtlx.GetIdAttr().Get()), None
        if mtlx and mtlx.GetIdAttr().Get() == "ND_UsdPreviewSurface_surfaceshader":
            shader = mtlx
        else:
            found = node_id or (mtlx.GetIdAttr().Get() if mtlx else None)
            warnings.append(f"{label}: no UsdPreviewSurface or known MaterialX surface "
                            f"(found {found or 'none'}); displayColor or grey used")
            return None, None
    reader = _Reader(shader, label, time, warnings)
    return _preview_surface(reader), reader.uv_name
