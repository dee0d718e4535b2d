"""UsdPreviewSurface -> Mitsuba ``principled`` BSDF dict (base_color, metallic, roughness).

Every slot gets all three parameters explicitly, so any of them can later be perturbed in place
(diffuse materials included: metallic 0)."""
from __future__ import annotations

import numpy as np
from pxr import Usd, UsdShade

#: UsdPreviewSurface fallbacks of the inputs that are converted.
DEFAULTS: dict[str, tuple[float, ...] | float] = {
    "diffuseColor": (0.18, 0.18, 0.18), "metallic": 0.0, "roughness": 0.5}
#: Inputs that are not converted, with the value at which ignoring them is exact.
_IGNORED_AT: dict[str, tuple[float, ...] | float] = {
    "emissiveColor": (0.0, 0.0, 0.0), "opacity": 1.0, "clearcoat": 0.0, "useSpecularWorkflow": 0,
    "ior": 1.5, "displacement": 0.0, "normal": (0.0, 0.0, 1.0)}


def principled(base_color, metallic: float, roughness: float) -> dict:
    """Mitsuba ``principled`` BSDF dict; base_color linear RGB in [0, 1]."""
    return {"type": "principled",
            "base_color": {"type": "rgb", "value": [float(c) for c in base_color]},
            "metallic": float(metallic), "roughness": float(roughness)}


def default_principled() -> dict:
    """The UsdPreviewSurface fallback material as a principled dict."""
    return principled(DEFAULTS["diffuseColor"], DEFAULTS["metallic"], DEFAULTS["roughness"])


def _input_value(shader: UsdShade.Shader, name: str, label: str, time: Usd.TimeCode,
                 warnings: list[str]):
    """Authored value of an input (following material-interface connections), or None.
    A connection to a shader output (a texture) is warned about and ignored."""
    inp = shader.GetInput(name)
    if not inp:
        return None
    attrs = inp.GetValueProducingAttributes()
    if attrs and UsdShade.Utils.GetType(attrs[0].GetName()) == UsdShade.AttributeType.Output:
        warnings.append(f"{label}: input {name} is connected to {attrs[0].GetPath()} "
                        "(textures are not supported); its default value is used")
        return None
    return attrs[0].Get(time) if attrs else inp.Get(time)


def convert_material(material: UsdShade.Material, time: Usd.TimeCode, warnings: list[str]) -> dict:
    """Principled dict for a material whose surface is a UsdPreviewSurface; any other material
    becomes the UsdPreviewSurface defaults, with a warning."""
    label = f"material {material.GetPath()}"
    shader = material.ComputeSurfaceSource()[0]
    if not shader or shader.GetIdAttr().Get() != "UsdPreviewSurface":
        warnings.append(f"{label}: no UsdPreviewSurface surface shader; default grey used")
        return default_principled()
    for name, exact in _IGNORED_AT.items():
        value = _input_value(shader, name, label, time, warnings)
        if value is not None and not np.allclose(np.asarray(value, dtype=float), exact):
            warnings.append(f"{label}: input {name} = {value} is not supported; ignored")
    values = {}
    for name, default in DEFAULTS.items():
        value = _input_value(shader, name, label, time, warnings)
        value = np.asarray(default if value is None else value, dtype=float)
        clipped = np.clip(value, 0.0, 1.0)
        if not np.array_equal(clipped, value):
            warnings.append(f"{label}: {name} = {value.tolist()} clipped to [0, 1]")
        values[name] = clipped
    return principled(values["diffuseColor"], values["metallic"], values["roughness"])
