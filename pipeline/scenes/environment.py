"""Environment maps in Mitsuba: the ``envmap`` emitter built for a DomeLight, its state
(equirectangular radiance, rotation, scale) and how an environment sample or light sample
changes it. Mitsuba's envmap stores its data with one wrap-around column on each side, so the
traverse ``data`` is written padded (``pad``)."""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from pipeline.scenes import procedural
from pipeline.scenes.converted import EnvironmentData
from pipeline.scenes.textures import load_texture
from schemas.perturbation import EnvironmentSample, LightSample, SkyEnvironmentSample, UniformEnvironmentSample

#: Size of the map of a constant environment (kept an envmap so that it can be perturbed).
CONSTANT_SHAPE = (8, 16)


@dataclass(frozen=True, eq=False)
class EnvState:
    """``radiance`` (H, W, 3) float32 linear, ``to_world`` (4, 4) rotation, ``scale`` factor."""

    radiance: np.ndarray
    to_world: np.ndarray
    scale: float


def rotation_y(angle_deg: float) -> np.ndarray:
    """4x4 rotation about +Y by ``angle_deg`` (counter-clockwise seen from above)."""
    c, s = math.cos(math.radians(angle_deg)), math.sin(math.radians(angle_deg))
    return np.array([[c, 0.0, s, 0.0], [0.0, 1.0, 0.0, 0.0], [-s, 0.0, c, 0.0], [0.0, 0.0, 0.0, 1.0]])


def base_env(env: EnvironmentData) -> EnvState:
    """The environment as the stage authored it."""
    if env.texture is None:
        radiance = np.broadcast_to(np.asarray(env.color, np.float32), (*CONSTANT_SHAPE, 3))
    else:
        radiance = load_texture(env.texture) * np.asarray(env.color, np.float32)
    return EnvState(np.ascontiguousarray(radiance, dtype=np.float32), env.to_world, env.scale)


def perturbed_env(base: EnvState, sample: EnvironmentSample | None,
                  light: LightSample | None) -> EnvState:
    """``base`` with the map replaced by a sample's family (scene: kept), rotated about +Y and
    scaled by the sample's intensity; a light sample scales and tints it further."""
    radiance, to_world, scale = base.radiance, base.to_world, base.scale
    if isinstance(sample, SkyEnvironmentSample):
        radiance = procedural.sky(sample.zenith, sample.horizon, sample.ground,
                                  sample.sun_elevation_deg, sample.sun_azimuth_deg, sample.sun_radiance)
    elif isinstance(sample, UniformEnvironmentSample):
        radiance = np.broadcast_to(np.asarray(sample.color, np.float32), (*CONSTANT_SHAPE, 3))
    if sample is not None:
        to_world = rotation_y(sample.rotation_deg) @ to_world
        scale = scale * sample.intensity
    if light is not None:
        radiance = radiance * np.asarray(light.tint, np.float32)
        scale = scale * light.scale
    return EnvState(np.ascontiguousarray(radiance, dtype=np.float32), to_world, scale)


def pad(radiance: np.ndarray) -> np.ndarray:
    """Mitsuba envmap storage: the last column prepended and the first appended."""
    return np.ascontiguousarray(np.concatenate([radiance[:, -1:], radiance, radiance[:, :1]], axis=1))


def envmap_dict(state: EnvState) -> dict:
    import mitsuba as mi

    return {"type": "envmap", "bitmap": mi.Bitmap(state.radiance), "scale": float(state.scale),
            "to_world": mi.ScalarTransform4f(state.to_world)}


def write_env(params, key: str, state: EnvState) -> None:
    """Write ``state`` into the envmap ``key`` (the caller calls ``update``)."""
    import mitsuba as mi

    params[f"{key}.data"] = mi.TensorXf(pad(state.radiance))
    params[f"{key}.to_world"] = mi.ScalarTransform4f(state.to_world)
    params[f"{key}.scale"] = float(state.scale)
