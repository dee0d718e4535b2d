"""USD materials -> ``SlotMaterial`` (a Mitsuba principled BSDF), networks evaluated by
``shading_graph`` (constants, texture lookups with affine maps, primvar colours).

UsdPreviewSurface (also as ND_UsdPreviewSurface_surfaceshader): diffuseColor (constant, texture
or a UsdPrimvarReader colour), roughness and metallic, a textured ``normal`` as a normal map,
clearcoat / clearcoatRoughness, emissiveColor (constant or texture); ``opacity``: a constant
below 1 without opacityThreshold is approximated as a dielectric of index ``ior`` (spec_trans =
1 - opacity: glass), a texture (alpha) or a thresholded constant becomes a mask (cut-out with
opacityThreshold > 0, blended without). Approximated with a warning: the specular workflow
(metallic 0), displacement (ignored).

MaterialX surfaces ND_standard_surface, ND_open_pbr_surface and ND_gltf_pbr map base colour x
weight, metalness, specular roughness, transmission, IOR, coat, emission colour x weight,
opacity and normal onto the same parameters; every other input that differs from its nodedef
default is named in a warning (ignored by the principled approximation). Anything else yields
None (the caller falls back to the mesh's displayColor or a neutral grey)."""
from __future__ import annotations

import numpy as np
from pxr import Usd, UsdShade

from pipeline.scenes.converted import PrimvarColor, SlotMaterial, TextureRef
from pipeline.scenes.mtlx import nodedef_defaults
from pipeline.scenes.shading_graph import ShadingGraph, affine, mean_of

GREY = (0.18, 0.18, 0.18)
_PREVIEW_IDS = ("UsdPreviewSurface", "ND_UsdPreviewSurface_surfaceshader")
#: MaterialX surface id -> principled parameter -> (input name, weight input or None, fallback);
#: ``opacity`` and ``normal`` name the cut-out and normal inputs.
_MTLX: dict[str, dict[str, tuple]] = {
    "ND_standard_surface_surfaceshader": {
        "base_color": ("base_color", "base", (0.8, 0.8, 0.8)), "metallic": ("metalness", None, 0.0),
        "roughness": ("specular_roughness", None, 0.2), "spec_trans": ("transmission", None, 0.0),
        "eta": ("specular_IOR", None, 1.5), "clearcoat": ("coat", None, 0.0),
        "coat_roughness": ("coat_roughness", None, 0.1), "emission": ("emission_color", "emission", (1.0, 1.0, 1.0)),
        "opacity": ("opacity", None, 1.0), "normal": ("normal", None, (0.0, 0.0, 1.0))},
    "ND_open_pbr_surface_surfaceshader": {
        "base_color": ("base_color", "base_weight", (0.8, 0.8, 0.8)), "metallic": ("base_metalness", None, 0.0),
        "roughness": ("specular_roughness", None, 0.3), "spec_trans": ("transmission_weight", None, 0.0),
        "eta": ("specular_ior", None, 1.5), "clearcoat": ("coat_weight", None, 0.0),
        "coat_roughness": ("coat_roughness", None, 0.0),
        "emission": ("emission_color", "emission_luminance", (1.0, 1.0, 1.0)),
        "opacity": ("geometry_opacity", None, 1.0), "normal": ("geometry_normal", None, (0.0, 0.0, 1.0))},
    "ND_gltf_pbr_surfaceshader": {
        "base_color": ("base_color", None, (1.0, 1.0, 1.0)), "metallic": ("metallic", None, 1.0),
        "roughness": ("roughness", None, 1.0), "spec_trans": ("transmission", None, 0.0),
        "eta": ("ior", None, 1.5), "clearcoat": ("clearcoat", None, 0.0),
        "coat_roughness": ("clearcoat_roughness", None, 0.0),
        "emission": ("emissive", "emissive_strength", (0.0, 0.0, 0.0)),
        "opacity": ("alpha", None, 1.0), "normal": ("normal", None, (0.0, 0.0, 1.0))},
}
#: Inputs read besides the table (glTF alpha mode and cutoff).
_READ_TOO = {"alpha_mode", "alpha_cutoff"}


def default_material(color=GREY, source: str = "default") -> SlotMaterial:
    """A diffuse principled slot of ``color`` (linear RGB)."""
    return SlotMaterial(base_color=tuple(float(c) for c in color), roughness=0.5, metallic=0.0,
                        source=source)


def _clip(value, name: str, graph: ShadingGraph):
    """Constants clipped to [0, 1] (with a warning), as a float or a tuple; textures and primvar
    colours pass through."""
    if isinstance(value, TextureRef | PrimvarColor):
        return value
    clipped = np.clip(value, 0.0, 1.0)
    if not np.array_equal(clipped, value):
        graph.warn(f"{name} = {np.asarray(value).tolist()} clipped to [0, 1]")
    return tuple(float(c) for c in clipped) if len(clipped) > 1 else float(clipped[0])


def _scalar(graph: ShadingGraph, value, name: str) -> float | TextureRef:
    """A roughness / metallic value: a float in [0, 1] or a single-channel texture."""
    if isinstance(value, PrimvarColor):
        value = np.asarray(value.fallback[:1])
    return _clip(value, name, graph)


def _first(value) -> float:
    """The first component of a constant (or of a varying value's average)."""
    return float(np.atleast_1d(mean_of(value))[0])


def _emission(value) -> tuple | TextureRef | None:
    if isinstance(value, TextureRef):
        return value
    if isinstance(value, PrimvarColor):
        value = np.asarray(value.fallback) * np.asarray(value.scale)
    value = np.maximum(np.asarray(value, dtype=float), 0.0)
    return tuple(float(c) for c in value) if value.any() else None


def _opacity(graph: ShadingGraph, opacity, threshold: float) -> tuple[float | TextureRef, float, float]:
    """(mask opacity, threshold, spec_trans): a constant below 1 without threshold is glass."""
    if isinstance(opacity, PrimvarColor):
        opacity = np.asarray(opacity.fallback[:1])
    if isinstance(opacity, TextureRef):
        return opacity, threshold, 0.0
    value = float(np.clip(opacity[0], 0.0, 1.0))
    if value < 1.0 and threshold <= 0.0:
        return 1.0, 0.0, 1.0 - value
    return value, threshold, 0.0


def _normal_map(graph: ShadingGraph, normal) -> TextureRef | None:
    if isinstance(normal, TextureRef):
        return normal
    if not np.allclose(np.asarray(normal if not isinstance(normal, PrimvarColor) else normal.fallback), (0, 0, 1)):
        graph.warn(f"constant normal {np.asarray(normal).tolist()} ignored")
    return None


def _preview_surface(graph: ShadingGraph, shader: UsdShade.Shader) -> SlotMaterial:
    base = _clip(graph.input(shader, "diffuseColor", GREY), "diffuseColor", graph)
    rough = _scalar(graph, graph.input(shader, "roughness", 0.5), "roughness")
    metal = _scalar(graph, graph.input(shader, "metallic", 0.0), "metallic")
    if int(graph.constant(shader, "useSpecularWorkflow", 0)[0]):
        graph.warn("specular workflow approximated as metallic 0 (specularColor ignored)")
        metal = 0.0
    opacity, threshold, spec_trans = _opacity(graph, graph.input(shader, "opacity", 1.0),
                                              float(graph.constant(shader, "opacityThreshold", 0.0)[0]))
    if float(graph.constant(shader, "displacement", 0.0)[0]) != 0.0:
        graph.warn("displacement ignored")
    return SlotMaterial(
        base_color=base, roughness=rough, metallic=metal, spec_trans=spec_trans,
        eta=float(np.clip(graph.constant(shader, "ior", 1.5)[0], 1.01, 3.0)),
        clearcoat=float(np.clip(graph.constant(shader, "clearcoat", 0.0)[0], 0, 1)),
        clearcoat_gloss=float(np.clip(1.0 - graph.constant(shader, "clearcoatRoughness", 0.01)[0], 0, 1)),
        normal_map=_normal_map(graph, graph.input(shader, "normal", (0.0, 0.0, 1.0))),
        opacity=opacity, opacity_threshold=threshold,
        emission=_emission(graph.input(shader, "emissiveColor", (0.0, 0.0, 0.0))))


def _ignored_inputs(graph: ShadingGraph, shader: UsdShade.Shader, node_id: str, used: set[str]) -> None:
    defaults = nodedef_defaults(node_id)
    for inp in shader.GetInputs():
        name = inp.GetBaseName()
        if name in used:
            continue
        if inp.HasConnectedSource():
            graph.warn(f"MaterialX input {name} (connected) ignored by the principled approximation")
            continue
        value = inp.Get(graph.time)
        default = defaults.get(name)
        if value is None or default is None:
            continue
        try:
            same = np.allclose(np.asarray(value, dtype=float).ravel(),
                               np.asarray([float(v) for v in default.split(",")]) if default else 0.0)
        except (TypeError, ValueError):
            same = str(value) == default
        if not same:
            text = ", ".join(f"{v:.4g}" for v in np.ravel(value)) if not isinstance(value, str) else value
            graph.warn(f"MaterialX input {name} = {text} ignored by the principled approximation")


def _materialx(graph: ShadingGraph, shader: UsdShade.Shader, node_id: str) -> SlotMaterial:
    table = _MTLX[node_id]

    def get(key: str):
        name, weight, fallback = table[key]
        value = graph.input(shader, name, fallback)
        if weight is None:
            return value
        w = graph.constant(shader, weight, 1.0 if key != "emission" else 0.0)
        return value * w if isinstance(value, np.ndarray) else affine(value, w, np.zeros(1))

    threshold = 0.0
    if node_id == "ND_gltf_pbr_surfaceshader":
        mode = int(graph.constant(shader, "alpha_mode", 0.0)[0])
        threshold = float(graph.constant(shader, "alpha_cutoff", 0.5)[0]) if mode == 1 else 0.0
        opacity_in = get("opacity") if mode else np.ones(1)
    else:
        opacity_in = get("opacity")
    opacity, threshold, glass = _opacity(graph, opacity_in, threshold)
    spec_trans = get("spec_trans")
    _ignored_inputs(graph, shader, node_id, {v[0] for v in table.values()} | {v[1] for v in table.values()}
                    | _READ_TOO)
    return SlotMaterial(
        base_color=_clip(get("base_color"), "base_color", graph),
        roughness=_scalar(graph, get("roughness"), "roughness"),
        metallic=_scalar(graph, get("metallic"), "metallic"),
        spec_trans=max(glass, float(np.clip(_first(spec_trans), 0, 1))),
        eta=float(np.clip(_first(get("eta")), 1.01, 3.0)),
        clearcoat=float(np.clip(_first(get("clearcoat")), 0, 1)),
        clearcoat_gloss=float(np.clip(1.0 - _first(get("coat_roughness")), 0, 1)),
        normal_map=_normal_map(graph, get("normal")), opacity=opacity, opacity_threshold=threshold,
        emission=_emission(get("emission")), source=f"MaterialX {node_id}")


def convert_material(material: UsdShade.Material, time: Usd.TimeCode, warnings: list[str],
                     max_texture_size: int) -> tuple[SlotMaterial | None, str | None]:
    """(slot, UV primvar name its textures read or None); textures load at most
    ``max_texture_size`` texels on a side. The slot is None when the material has no surface
    this module understands (a warning says so)."""
    label = f"material {material.GetPath()}"
    graph = ShadingGraph(label, time, warnings, max_texture_size)
    found = []
    for context in ("", "mtlx"):
        shader = material.ComputeSurfaceSource(context)[0] if context else material.ComputeSurfaceSource()[0]
        node_id = shader.GetIdAttr().Get() if shader else None
        found.append(node_id)
        if node_id in _PREVIEW_IDS:
            return _preview_surface(graph, shader), graph.uv_name
        if node_id in _MTLX:
            return _materialx(graph, shader, node_id), graph.uv_name
    warnings.append(f"{label}: no UsdPreviewSurface or known MaterialX surface (found "
                    f"{next((f for f in found if f), 'none')}); displayColor or grey used")
    return None, None
