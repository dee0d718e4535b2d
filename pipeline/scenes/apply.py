"""In-place perturbation of a built scene through ``mi.traverse`` (one ``params.update()``, no
reload, the compiled kernels are kept). Every dimension is set absolutely: whatever an earlier
perturbation changed and this one does not mention is restored to the stage's value, so the
result depends on the perturbation alone, never on what was applied before.

Costs: textures are regenerated per distinct material sample (cached) and uploaded; moving a
mesh rewrites its vertices and rebuilds the acceleration structure (BVH)."""
from __future__ import annotations

import math

import mitsuba as mi
import numpy as np

from pipeline.scenes.converted import EnvironmentData, InstancesData, MeshData
from pipeline.scenes.environment import perturbed_env, write_env
from pipeline.scenes.errors import SceneError
from pipeline.scenes.materials import slot_state
from pipeline.scenes.mitsuba import SceneInfo, look_at, scene_info
from pipeline.scenes.slots import read_slot, write_slot
from schemas.perturbation import LightSample, Perturbation, TransformSample

#: Radiance parameter of each emitter dict type.
_EMISSION_KEY = {"rectangle": "emitter.radiance", "disk": "emitter.radiance", "sphere": "emitter.radiance",
                 "cylinder": "emitter.radiance", "point": "intensity", "directional": "irradiance"}


def _emission(entry: dict) -> np.ndarray:
    node = entry
    for part in _EMISSION_KEY[entry["type"]].split("."):
        node = node[part]
    return np.asarray(node["value"], dtype=float)


def rigid(pivot, sample: TransformSample) -> np.ndarray:
    """4x4 rotation about +Y through ``pivot`` (metres) by ``rotate_deg``, then translation."""
    c, s = math.cos(math.radians(sample.rotate_deg)), math.sin(math.radians(sample.rotate_deg))
    rot = np.array([[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]])
    m = np.eye(4)
    m[:3, :3] = rot
    m[:3, 3] = np.asarray(pivot) - rot @ np.asarray(pivot) + np.asarray(sample.translate)
    return m


def _snapshot(params, info: SceneInfo, key: str) -> np.ndarray:
    """The value of an emitter or instance parameter before any perturbation (numpy)."""
    if key not in info.base:
        value = params[key]
        info.base[key] = (np.array(value.matrix).reshape(4, 4) if hasattr(value, "matrix")
                          else np.array(value, dtype=float).ravel())
    return info.base[key]


def _move(params, info: SceneInfo, key: str, m: np.ndarray) -> None:
    """Place the entry ``key`` at ``m`` applied to its base placement."""
    entry = info.conv.scene_dict[key]
    lin, shift = m[:3, :3], m[:3, 3]
    if isinstance(entry, MeshData):
        params[f"{key}.vertex_positions"] = mi.Float((entry.positions @ lin.T + shift).astype(np.float32).ravel())
        if entry.normals is not None:
            params[f"{key}.vertex_normals"] = mi.Float((entry.normals @ lin.T).astype(np.float32).ravel())
    elif isinstance(entry, InstancesData):
        for i, to_world in enumerate(entry.to_worlds):
            params[f"{key}__{i}.to_world"] = mi.ScalarTransform4f(m @ to_world)
    elif isinstance(entry, dict) and entry["type"] == "point":
        p = _snapshot(params, info, f"{key}.position")
        params[f"{key}.position"] = mi.Point3f(*[float(v) for v in lin @ p + shift])
    elif isinstance(entry, dict):
        params[f"{key}.to_world"] = mi.ScalarTransform4f(m @ _snapshot(params, info, f"{key}.to_world"))


def _transforms(params, info: SceneInfo, transforms: dict[str, TransformSample]) -> None:
    conv = info.conv
    matrices = {p: rigid(conv.pivots[p], s) for p, s in transforms.items()}
    for key in sorted({k for p in info.moved | set(transforms) for k in conv.keys_under(p)}):
        if isinstance(conv.scene_dict[key], EnvironmentData):
            continue  # the environment turns with environment.rotation_deg
        src = conv.sources[key]
        m = np.eye(4)
        for prim in sorted((p for p in matrices if src == p or src.startswith(p.rstrip("/") + "/")),
                           key=len):
            m = m @ matrices[prim]  # outer prims first: inner motions apply before outer ones
        _move(params, info, key, m)
    info.moved = set(transforms)


def _lights(params, info: SceneInfo, lights: dict[str, LightSample]) -> None:
    conv = info.conv
    keys = conv.light_keys()
    for prim in sorted(info.lit | set(lights)):
        entry = conv.scene_dict[keys[prim]]
        if isinstance(entry, EnvironmentData):
            continue  # written with the environment
        sample = lights.get(prim, LightSample(scale=1.0))
        value = _emission(entry) * sample.scale * np.asarray(sample.tint)
        params[f"{keys[prim]}.{_EMISSION_KEY[entry['type']]}.value"] = mi.Color3f(*[float(v) for v in value])
    info.lit = set(lights)


def _environment(params, info: SceneInfo, p: Perturbation) -> None:
    key = info.conv.environment_key()
    if key is None:
        return
    light = p.lights.get(info.conv.sources[key])
    if p.environment is None and light is None and not info.env_changed:
        return
    write_env(params, key, perturbed_env(info.env, p.environment, light))
    info.env_changed = p.environment is not None or light is not None


def _materials(params, info: SceneInfo, p: Perturbation) -> None:
    """Slots of ``p`` get their family's state; slots changed before and not now get back the
    stage's state, read from the scene before its first change (so no copy of the stage's
    textures is kept for slots that are never perturbed)."""
    for slot in sorted(info.changed_slots | set(p.materials)):
        material = info.conv.scene_dict[slot]
        if slot not in info.slot_states:
            info.slot_states[slot] = read_slot(params, slot, material)
        state = slot_state(p.materials[slot]) if slot in p.materials else info.slot_states[slot]
        write_slot(params, slot, material, state)
    info.changed_slots = set(p.materials)


def check_perturbation(info: SceneInfo, p: Perturbation) -> None:
    """SceneError naming the field when ``p`` refers to what the scene does not have."""
    conv = info.conv
    problems = [(f"unknown material slot(s) {sorted(set(p.materials) - set(conv.slots))}; this "
                 f"scene's slots are {sorted(conv.slots)}", set(p.materials) - set(conv.slots)),
                ("environment: this scene has no DomeLight to perturb",
                 p.environment is not None and conv.environment_key() is None),
                (f"transforms: unknown prim(s) {sorted(q for q in p.transforms if not conv.movable(q))} "
                 "(or without geometry or lights)", any(not conv.movable(q) for q in p.transforms)),
                (f"lights: {sorted(set(p.lights) - set(conv.light_keys()))} are not lights of this "
                 f"scene; lights: {sorted(conv.light_keys())}", set(p.lights) - set(conv.light_keys()))]
    for message, failed in problems:
        if failed:
            raise SceneError(message)


def apply_perturbation(scene: mi.Scene, perturbation: Perturbation) -> None:
    """Set the camera (origin/target/up in metres, roll and horizontal fov in degrees), the
    material of each named slot, the environment, prim transforms and light emission of
    ``perturbation`` in place, restoring everything else to the stage's values."""
    info = scene_info(scene)
    check_perturbation(info, perturbation)
    params = mi.traverse(scene)
    cam = perturbation.camera
    params["sensor.to_world"] = look_at(cam.origin, cam.target, cam.up, cam.roll_deg)
    params["sensor.x_fov"] = float(cam.fov_deg)
    _materials(params, info, perturbation)
    _environment(params, info, perturbation)
    _transforms(params, info, perturbation.transforms)
    _lights(params, info, perturbation.lights)
    params.update()
