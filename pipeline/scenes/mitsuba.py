"""Scene loading, Mitsuba scene building and in-place perturbation.

Traverse keys of a built scene (stable because the slot BSDFs come first in the scene dict and
the scene is loaded with ``optimize=False``): ``sensor.to_world``, ``sensor.x_fov`` (degrees)
and, per material slot, ``<slot>.base_color.value`` (Color3f, linear RGB),
``<slot>.metallic.value`` and ``<slot>.roughness.value`` (Float)."""
from __future__ import annotations

from pathlib import Path

import mitsuba as mi
import numpy as np

from pipeline.render.variant import select_variant
from pipeline.scenes.assets import check_inside
from pipeline.scenes.converted import ConvertedScene, MeshData, SceneCamera
from pipeline.scenes.errors import SceneError
from pipeline.scenes.library import BUILTIN_SCENES, builtin_scene_path
from pipeline.scenes.usd import convert_stage, open_stage
from schemas.perturbation import Perturbation

__all__ = ["ConvertedScene", "apply_perturbation", "build_scene", "load_scene", "scene_slots"]

SCENE_SUFFIXES = (".usd", ".usda", ".usdc")
#: Sensor used when the stage has no camera: at the origin, looking along +Z.
DEFAULT_CAMERA = SceneCamera(origin=(0.0, 0.0, 0.0), target=(0.0, 0.0, 1.0), up=(0.0, 1.0, 0.0),
                             fov_deg=45.0, aspect=1.0)


def _ensure_variant() -> None:
    if mi.variant() is None:
        select_variant()


def _choices() -> str:
    return (f"built-in scenes: {', '.join(sorted(BUILTIN_SCENES))}; otherwise pass a path to a "
            f"{'/'.join(SCENE_SUFFIXES)} file")


def load_scene(ref: str, root: str | Path | None = None) -> ConvertedScene:
    """Convert a built-in scene (by name) or a USD file. With ``root``, a relative path is taken
    relative to it, and the file, every layer it composes and every asset path it holds must lie
    inside it (SceneError otherwise); built-in scenes are not confined."""
    if ref in BUILTIN_SCENES:
        return convert_stage(open_stage(builtin_scene_path(ref)))
    path = Path(ref).expanduser()
    if root is not None:
        path = Path(root) / path
        check_inside(path, Path(root), "scene")
    if path.suffix.lower() not in SCENE_SUFFIXES:
        raise SceneError(f"unknown scene {ref!r}; {_choices()}")
    if not path.is_file():
        raise SceneError(f"scene file {path} not found; {_choices()}")
    return convert_stage(open_stage(path, None if root is None else Path(root)))


def _look_at(origin, target, up) -> mi.ScalarTransform4f:
    """Camera-to-world transform; SceneError for a zero view direction or an up vector
    parallel to it (they would give a NaN matrix and a black image)."""
    d = np.asarray(target, dtype=float) - np.asarray(origin, dtype=float)
    if np.linalg.norm(d) < 1e-9 or np.linalg.norm(np.cross(d / np.linalg.norm(d), up)) < 1e-6:
        raise SceneError(f"degenerate camera: origin {list(origin)}, target {list(target)}, "
                         f"up {list(up)} (target must differ from origin, up must not be parallel)")
    return mi.ScalarTransform4f().look_at(origin=[float(v) for v in origin],
                                          target=[float(v) for v in target],
                                          up=[float(v) for v in up])


def _mesh(name: str, data: MeshData, bsdf: mi.BSDF) -> mi.Mesh:
    props = mi.Properties()
    props["bsdf"] = bsdf
    mesh = mi.Mesh(name, vertex_count=len(data.positions), face_count=len(data.faces),
                   props=props, has_vertex_normals=data.normals is not None)
    params = mi.traverse(mesh)
    params["vertex_positions"] = mi.Float(data.positions.ravel())
    params["faces"] = mi.UInt32(data.faces.ravel())
    if data.normals is not None:
        params["vertex_normals"] = mi.Float(data.normals.ravel())
    params.update()
    return mesh


def mitsuba_dict(conv: ConvertedScene) -> dict:
    """Scene dict with fresh Mitsuba objects (slot BSDFs first, then shapes and emitters);
    every call gives objects that no other scene shares."""
    _ensure_variant()
    bsdfs = {slot: mi.load_dict(conv.scene_dict[slot]) for slot in conv.slots}
    d: dict = {"type": "scene", **bsdfs}
    for key, value in conv.scene_dict.items():
        if key in bsdfs:
            continue
        if isinstance(value, MeshData):
            d[key] = _mesh(key, value, bsdfs[value.slot])
        else:
            d[key] = {k: mi.ScalarTransform4f(v) if isinstance(v, np.ndarray) else v
                      for k, v in value.items()}
    return d


def scene_slots(scene: mi.Scene | mi.SceneParameters) -> list[str]:
    """Material slots of a scene built by ``build_scene`` (top-level principled BSDFs)."""
    params = scene if isinstance(scene, mi.SceneParameters) else mi.traverse(scene)
    suffix = ".base_color.value"
    return sorted(k[: -len(suffix)] for k in params.keys()
                  if k.endswith(suffix) and "." not in k[: -len(suffix)])


def build_scene(conv: ConvertedScene, width: int, height: int, integrator: dict) -> mi.Scene:
    """Mitsuba scene: the converted content, a perspective sensor named ``sensor`` (the stage
    camera, else ``DEFAULT_CAMERA``; horizontal fov), an hdrfilm of ``width`` x ``height`` pixels
    with a box filter, an independent sampler and ``integrator``. Loaded with optimize=False.
    The caller picks the film size; the stage's film aspect is ``conv.camera.aspect``."""
    cam = conv.camera or DEFAULT_CAMERA
    d = mitsuba_dict(conv)
    d["sensor"] = {
        "type": "perspective", "fov_axis": "x", "fov": cam.fov_deg,
        "to_world": _look_at(cam.origin, cam.target, cam.up),
        "film": {"type": "hdrfilm", "width": width, "height": height,
                 "rfilter": {"type": "box"}, "pixel_format": "rgb"},
        "sampler": {"type": "independent"}}
    d["integrator"] = integrator
    scene = mi.load_dict(d, optimize=False)
    missing = sorted(set(conv.slots) - set(scene_slots(scene)))
    if missing:
        raise SceneError(f"material slots {missing} are not exposed as '<slot>.base_color.value' "
                         "by mi.traverse (the slot BSDFs must precede the shapes in the dict)")
    return scene


def apply_perturbation(scene: mi.Scene, perturbation: Perturbation) -> None:
    """Set the camera (origin/target/up in metres, horizontal fov in degrees) and each named
    slot's base_color/roughness/metallic in place (one ``params.update()``, no reload)."""
    params = mi.traverse(scene)
    if "sensor.to_world" not in params:
        raise SceneError("scene has no sensor named 'sensor'; build it with build_scene")
    slots = scene_slots(params)
    unknown = sorted(set(perturbation.materials) - set(slots))
    if unknown:
        raise SceneError(f"unknown material slot(s) {unknown}; this scene's slots are {slots}")
    cam = perturbation.camera
    params["sensor.to_world"] = _look_at(cam.origin, cam.target, cam.up)
    params["sensor.x_fov"] = float(cam.fov_deg)
    for slot, material in perturbation.materials.items():
        params[f"{slot}.base_color.value"] = mi.Color3f(*[float(c) for c in material.base_color])
        params[f"{slot}.metallic.value"] = float(material.metallic)
        params[f"{slot}.roughness.value"] = float(material.roughness)
    params.update()
