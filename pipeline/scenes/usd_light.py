"""UsdLux lights -> Mitsuba emitter entries (dicts with 4x4 numpy ``to_world``, or
``EnvironmentData`` for a DomeLight).

Emission = color * intensity * 2^exposure, times the blackbody colour (luminance 1) when
enableColorTemperature is set. Rect, Disk, Sphere and Cylinder lights are area emitters on
Mitsuba shapes (radiance divided by the world-space emitting area when ``normalize``);
treatAsPoint spheres become point lights of the same power. DistantLight becomes a
``directional`` emitter (a delta: ``angle`` only sets the unnormalized irradiance, radiance x the
disk's solid angle 2 pi (1 - cos(angle / 2)); shadows are hard). DomeLight and DomeLight_1
become an environment map (latlong or automatic textures, OpenEXR orientation: longitude 0 at +Z,
90 degrees at +X) or a constant environment. Ignored with a warning: light textures on RectLight,
ShapingAPI, treatAsLine, non-latlong dome formats."""
from __future__ import annotations

import math

import numpy as np
from pxr import Sdf, Usd, UsdLux

from pipeline.scenes.converted import EnvironmentData, TextureRef

LIGHT_TYPES = ("RectLight", "DiskLight", "SphereLight", "CylinderLight", "DistantLight",
               "DomeLight", "DomeLight_1")
_FLIP_Z = np.diag([1.0, -1.0, -1.0, 1.0])  # Mitsuba emits along +Z, UsdLux along -Z


def _rgb(value: np.ndarray) -> dict:
    return {"type": "rgb", "value": [float(v) for v in value]}


def _area(radiance: np.ndarray) -> dict:
    return {"type": "area", "radiance": _rgb(radiance)}


def nearest_rotation(linear: np.ndarray) -> np.ndarray:
    """The rotation closest to a 3x3 linear map (drops scale and shear)."""
    u, _, vt = np.linalg.svd(linear)
    r = u @ vt
    return r if np.linalg.det(r) > 0 else u @ np.diag([1.0, 1.0, -1.0]) @ vt


class LightReader:
    """Converts the lights of one stage (``time``, stage ``up_axis``; dome textures load at most
    ``max_texture_size`` texels on a side), collecting warnings."""

    def __init__(self, time: Usd.TimeCode, up_axis: str, warnings: list[str], max_texture_size: int):
        self.time, self.up_axis, self.warnings, self.max_size = time, up_axis, warnings, max_texture_size

    def emission(self, prim: Usd.Prim, area_m2: float | None) -> np.ndarray:
        """Linear RGB emission of a light; divided by ``area_m2`` when it normalizes."""
        api, t = UsdLux.LightAPI(prim), self.time
        value = (np.array(api.GetColorAttr().Get(t), dtype=float) * api.GetIntensityAttr().Get(t)
                 * 2.0 ** api.GetExposureAttr().Get(t))
        if api.GetEnableColorTemperatureAttr().Get(t):
            value = value * np.array(UsdLux.BlackbodyTemperatureAsRgb(api.GetColorTemperatureAttr().Get(t)))
        for name in ("diffuse", "specular"):
            factor = api.GetDiffuseAttr() if name == "diffuse" else api.GetSpecularAttr()
            if factor.Get(t) != 1.0:
                self.warnings.append(f"light {prim.GetPath()}: inputs:{name} = {factor.Get(t)} ignored")
        if prim.HasAPI(UsdLux.ShapingAPI):
            self.warnings.append(f"light {prim.GetPath()}: ShapingAPI (spot cone, IES) ignored")
        normalize = api.GetNormalizeAttr().Get(t)
        return value / area_m2 if normalize and area_m2 else value

    def convert(self, prim: Usd.Prim, world: np.ndarray) -> dict | EnvironmentData:
        """Entry for light ``prim`` whose local -> Mitsuba world matrix is ``world`` (4x4)."""
        kind = prim.GetTypeName()

        def get(name: str):
            attr = prim.GetAttribute(f"inputs:{name}") or prim.GetAttribute(name)
            return attr.Get(self.time)

        if kind in ("RectLight", "DiskLight"):
            if kind == "RectLight" and get("texture:file"):
                self.warnings.append(f"RectLight {prim.GetPath()}: texture ignored")
            half = (get("width") / 2, get("height") / 2) if kind == "RectLight" else (get("radius"),) * 2
            to_world = world @ np.diag([half[0], half[1], 1.0, 1.0]) @ _FLIP_Z
            area = float(np.linalg.norm(np.cross(to_world[:3, 0], to_world[:3, 1])))
            area *= 4.0 if kind == "RectLight" else math.pi
            return {"type": "rectangle" if kind == "RectLight" else "disk", "to_world": to_world,
                    "emitter": _area(self.emission(prim, area))}
        if kind == "SphereLight":
            radius = get("radius") * float(np.cbrt(abs(np.linalg.det(world[:3, :3]))))
            rgb = self.emission(prim, 4.0 * math.pi * radius ** 2)
            center = [float(v) for v in world[:3, 3]]
            if get("treatAsPoint"):  # same power as the sphere: I = L pi r^2
                return {"type": "point", "position": center, "intensity": _rgb(rgb * math.pi * radius ** 2)}
            return {"type": "sphere", "center": center, "radius": float(radius), "emitter": _area(rgb)}
        if kind == "CylinderLight":
            if get("treatAsLine"):
                self.warnings.append(f"CylinderLight {prim.GetPath()}: treatAsLine ignored")
            length, radius = get("length"), get("radius")
            local = np.array([[0.0, 0.0, length, -length / 2], [radius, 0.0, 0.0, 0.0],
                              [0.0, radius, 0.0, 0.0], [0.0, 0.0, 0.0, 1.0]])
            to_world = world @ local
            r_world = float(np.linalg.norm(to_world[:3, 0]))
            area = 2.0 * math.pi * r_world * float(np.linalg.norm(to_world[:3, 2]))
            return {"type": "cylinder", "to_world": to_world, "emitter": _area(self.emission(prim, area))}
        if kind == "DistantLight":
            return self.distant(prim, world)
        return self.dome(prim, world)

    def distant(self, prim: Usd.Prim, world: np.ndarray) -> dict:
        api = UsdLux.LightAPI(prim)
        angle = math.radians(float(prim.GetAttribute("inputs:angle").Get(self.time)))
        rgb = self.emission(prim, None)
        if not api.GetNormalizeAttr().Get(self.time):
            if angle <= 0.0:
                self.warnings.append(f"DistantLight {prim.GetPath()}: angle 0 without normalize; "
                                     "intensity taken as irradiance")
            else:
                rgb = rgb * 2.0 * math.pi * (1.0 - math.cos(angle / 2.0))
        direction = world[:3, :3] @ [0.0, 0.0, -1.0]
        return {"type": "directional", "direction": [float(v) for v in direction / np.linalg.norm(direction)],
                "irradiance": _rgb(rgb)}

    def dome(self, prim: Usd.Prim, world: np.ndarray) -> EnvironmentData:
        api, t = UsdLux.LightAPI(prim), self.time
        rotation = nearest_rotation(world[:3, :3])
        pole = prim.GetAttribute("poleAxis").Get(t) if prim.GetTypeName() == "DomeLight_1" else "Y"
        if pole == "Z" or (pole == "scene" and self.up_axis == "Z"):
            rotation = rotation @ np.array([[1.0, 0.0, 0.0], [0.0, 0.0, -1.0], [0.0, 1.0, 0.0]])
        to_world = np.eye(4)
        to_world[:3, :3] = rotation
        color = np.array(api.GetColorAttr().Get(t), dtype=float)
        if api.GetEnableColorTemperatureAttr().Get(t):
            color = color * np.array(UsdLux.BlackbodyTemperatureAsRgb(api.GetColorTemperatureAttr().Get(t)))
        scale = float(api.GetIntensityAttr().Get(t) * 2.0 ** api.GetExposureAttr().Get(t))
        texture = None
        asset = prim.GetAttribute("inputs:texture:file").Get(t)
        fmt = prim.GetAttribute("inputs:texture:format").Get(t) or "automatic"
        if isinstance(asset, Sdf.AssetPath) and asset.path:
            if fmt not in ("automatic", "latlong"):
                self.warnings.append(f"DomeLight {prim.GetPath()}: texture format {fmt} is not "
                                     "supported (latlong only); constant colour used")
            elif not asset.resolvedPath:
                self.warnings.append(f"DomeLight {prim.GetPath()}: texture {asset.path!r} not "
                                     "found; constant colour used")
            else:
                texture = TextureRef(path=asset.resolvedPath, color_space="auto", max_size=self.max_size)
        return EnvironmentData(texture=texture, color=tuple(float(c) for c in color), scale=scale,
                               to_world=to_world)
