"""Mitsuba scene building from a ``ConvertedScene``.

``build_scene`` registers what in-place perturbation needs (the converted scene and the base
state of every slot and of the environment) under a token it sets as the scene's id, so
``apply_perturbation(scene, perturbation)`` works on the scene object alone. The registry keeps
every pinned scene (``pin_scene``: the render-ready scene cache of ``pipeline.render.scene``
pins what it holds and releases what it evicts) and the ``REGISTRY_SIZE`` most recently built
unpinned ones.

Traverse keys of a built scene (stable: the scene is loaded with ``optimize=False`` and the slot
BSDFs come first): ``sensor.to_world``, ``sensor.x_fov`` (degrees); per slot, under
``principled_prefix(slot)``: ``base_color``, ``roughness``, ``metallic`` bitmaps (``.data``,
``.to_uv``), ``spec_trans.value``, ``eta``, ``clearcoat.value``, ``clearcoat_gloss.value``;
per mesh ``<key>.vertex_positions`` / ``vertex_normals``; per instance ``<key>__<i>.to_world``;
the environment ``<key>.data`` (padded), ``.to_world``, ``.scale``."""
from __future__ import annotations

import math
import uuid
from collections import OrderedDict
from dataclasses import dataclass, field

import mitsuba as mi
import numpy as np

from pipeline.core.variant import select_variant
from pipeline.scenes.converted import (
    ConvertedScene,
    EnvironmentData,
    InstancesData,
    MeshData,
    PrimvarColor,
    ShapeGroupData,
    SlotMaterial,
    TextureRef,
)
from pipeline.scenes.environment import EnvState, base_env, envmap_dict
from pipeline.scenes.errors import SceneError
from pipeline.scenes.framing import framing_camera, scene_bounds
from pipeline.scenes.slots import COLOR_ATTRIBUTE, SlotState, base_state, slot_bsdf
from pipeline.scenes.textures import load_texture

REGISTRY_SIZE = 32


@dataclass(eq=False)
class SceneInfo:
    """What ``apply_perturbation`` needs about a built scene: the conversion, the base state of
    the environment, of each slot it changed (read back before the first change) and snapshots
    of emitter parameters it changed (numpy), and which slots / prims / lights it left away from
    their base state."""

    conv: ConvertedScene
    env: EnvState | None
    slot_states: dict[str, SlotState] = field(default_factory=dict)
    base: dict[str, np.ndarray] = field(default_factory=dict)
    changed_slots: set[str] = field(default_factory=set)
    moved: set[str] = field(default_factory=set)
    lit: set[str] = field(default_factory=set)
    env_changed: bool = False
    preview_sensor: object = None
    pinned: bool = False


_REGISTRY: OrderedDict[str, SceneInfo] = OrderedDict()


def _ensure_variant() -> None:
    if mi.variant() is None:
        select_variant()


def rolled_up(origin, target, up, roll_deg: float) -> np.ndarray:
    """``up`` rotated by ``roll_deg`` about the view direction (right-hand rule about the
    forward direction); SceneError for a zero view direction or an up vector parallel to it."""
    d = np.asarray(target, dtype=float) - np.asarray(origin, dtype=float)
    u = np.asarray(up, dtype=float)
    if np.linalg.norm(d) < 1e-9 or np.linalg.norm(np.cross(d / np.linalg.norm(d), u)) < 1e-6:
        raise SceneError(f"degenerate camera: origin {list(origin)}, target {list(target)}, "
                         f"up {list(up)} (target must differ from origin, up must not be parallel)")
    k = d / np.linalg.norm(d)
    c, s = math.cos(math.radians(roll_deg)), math.sin(math.radians(roll_deg))
    return u * c + np.cross(k, u) * s + k * float(k @ u) * (1.0 - c)


def look_at(origin, target, up, roll_deg: float = 0.0) -> mi.ScalarTransform4f:
    """Camera-to-world transform (metres) with the up vector rolled by ``roll_deg``."""
    rolled = rolled_up(origin, target, up, roll_deg)
    return mi.ScalarTransform4f().look_at(origin=[float(v) for v in origin],
                                          target=[float(v) for v in target],
                                          up=[float(v) for v in rolled])


def _radiance(emission: tuple | TextureRef) -> dict:
    """Area-emitter radiance: a constant, or a 3-channel texture (linear, repeating)."""
    if not isinstance(emission, TextureRef):
        return {"type": "rgb", "value": [float(c) for c in emission]}
    data = np.ascontiguousarray(load_texture(emission), dtype=np.float32)
    return {"type": "bitmap", "bitmap": mi.Bitmap(data), "raw": True, "filter_type": "bilinear",
            "wrap_mode": "repeat", "to_uv": mi.ScalarAffineTransform3f(mi.ScalarMatrix3f(
                np.asarray(emission.uv_transform).reshape(3, 3)))}


def _mesh(name: str, data: MeshData, bsdf: mi.BSDF, material: SlotMaterial, emissive: bool) -> mi.Mesh:
    props = mi.Properties()
    props["bsdf"] = bsdf
    if emissive and material.emission is not None:
        props["emitter"] = mi.load_dict({"type": "area", "radiance": _radiance(material.emission)})
    mesh = mi.Mesh(name, vertex_count=len(data.positions), face_count=len(data.faces), props=props,
                   has_vertex_normals=data.normals is not None,
                   has_vertex_texcoords=data.uvs is not None)
    params = mi.traverse(mesh)
    params["vertex_positions"] = mi.Float(data.positions.ravel())
    params["faces"] = mi.UInt32(data.faces.ravel())
    if data.normals is not None:
        params["vertex_normals"] = mi.Float(data.normals.ravel())
    if data.uvs is not None:
        params["vertex_texcoords"] = mi.Float(data.uvs.ravel())
    params.update()
    if isinstance(material.base_color, PrimvarColor):
        base = material.base_color
        colors = data.colors if data.colors is not None else np.broadcast_to(
            np.asarray(base.fallback, np.float32), (len(data.positions), 3))
        mesh.add_attribute(COLOR_ATTRIBUTE, 3, mi.Float(np.ascontiguousarray(
            np.clip(colors * np.asarray(base.scale, np.float32), 0.0, 1.0), dtype=np.float32).ravel()))
    return mesh


def _emitter(value: dict) -> dict:
    return {k: mi.ScalarTransform4f(v) if isinstance(v, np.ndarray) else v for k, v in value.items()}


def mitsuba_dict(conv: ConvertedScene, env: EnvState | None) -> dict:
    """Scene dict with fresh Mitsuba objects (slot BSDFs in their stage state first, then shape
    groups, shapes, emitters and the environment); every call gives objects that no other scene
    shares. Each slot's textures are loaded, handed to Mitsuba and dropped before the next."""
    _ensure_variant()
    bsdfs = {slot: mi.load_dict(slot_bsdf(conv.scene_dict[slot], base_state(conv.scene_dict[slot])))
             for slot in conv.slots}
    d: dict = {"type": "scene", **bsdfs}
    for key, value in conv.scene_dict.items():
        if key in bsdfs:
            continue
        if isinstance(value, MeshData):
            d[key] = _mesh(key, value, bsdfs[value.slot], conv.scene_dict[value.slot], True)
        elif isinstance(value, ShapeGroupData):
            d[key] = {"type": "shapegroup", **{k: _mesh(k, m, bsdfs[m.slot], conv.scene_dict[m.slot], False)
                                               for k, m in value.meshes.items()}}
        elif isinstance(value, InstancesData):
            for i, to_world in enumerate(value.to_worlds):
                d[f"{key}__{i}"] = {"type": "instance", "shape": {"type": "ref", "id": value.group},
                                    "to_world": mi.ScalarTransform4f(to_world)}
        elif isinstance(value, EnvironmentData):
            d[key] = envmap_dict(env)
        else:
            d[key] = _emitter(value)
    return d


def near_clip(conv: ConvertedScene) -> float:
    """Sensor near-clip distance (metres): Mitsuba's 1 cm, less for scenes a few cm across."""
    bounds = scene_bounds(conv)
    size = float(np.linalg.norm(bounds[1] - bounds[0])) if bounds is not None else 1.0
    return float(np.clip(1e-3 * size, 1e-6, 1e-2))


def build_scene(conv: ConvertedScene, width: int, height: int, integrator: dict) -> mi.Scene:
    """Mitsuba scene: the converted content, a perspective sensor named ``sensor`` (the stage
    camera, else a camera framing the scene; horizontal fov; ``near_clip``), an hdrfilm of ``width`` x
    ``height`` pixels with a box filter, an independent sampler and ``integrator``. Loaded with
    optimize=False and registered for ``apply_perturbation``. The caller picks the film size;
    the stage's film aspect is ``conv.camera.aspect``."""
    _ensure_variant()
    cam = conv.camera or framing_camera(conv)
    env_key = conv.environment_key()
    env = base_env(conv.scene_dict[env_key]) if env_key else None
    d = mitsuba_dict(conv, env)
    d["sensor"] = {
        "type": "perspective", "fov_axis": "x", "fov": cam.fov_deg, "near_clip": near_clip(conv),
        "to_world": look_at(cam.origin, cam.target, cam.up),
        "film": {"type": "hdrfilm", "width": width, "height": height,
                 "rfilter": {"type": "box"}, "pixel_format": "rgb"},
        "sampler": {"type": "independent"}}
    d["integrator"] = integrator
    scene = mi.load_dict(d, optimize=False)
    token = f"mcdp-scene-{uuid.uuid4().hex}"
    scene.set_id(token)
    _REGISTRY[token] = SceneInfo(conv, env)
    unpinned = [t for t, info in _REGISTRY.items() if not info.pinned]
    for old in unpinned[:max(0, len(unpinned) - REGISTRY_SIZE)]:
        del _REGISTRY[old]
    return scene


def pin_scene(scene: mi.Scene) -> None:
    """Keep ``scene``'s registration however many scenes are built after it (until released)."""
    scene_info(scene).pinned = True


def release_scene(scene: mi.Scene) -> None:
    """Drop ``scene``'s registration (``apply_perturbation`` no longer accepts it)."""
    _REGISTRY.pop(scene.id(), None)


def scene_info(scene: mi.Scene) -> SceneInfo:
    """The registration of a scene built by ``build_scene``; SceneError for any other scene."""
    info = _REGISTRY.get(scene.id())
    if info is None:
        raise SceneError("scene was not built by pipeline.scenes.build_scene (or was released, or is "
                         f"an unpinned one of more than {REGISTRY_SIZE} scenes built since); build it "
                         "with build_scene (pipeline.render.scene caches render-ready scenes)")
    return info


def scene_slots(scene: mi.Scene) -> list[str]:
    """Material slots of a scene built by ``build_scene``, sorted."""
    return sorted(scene_info(scene).conv.slots)

