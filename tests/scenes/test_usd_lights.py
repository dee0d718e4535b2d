"""Light conversion against analytic expectations: disk, cylinder and distant lights, colour
temperature, dome textures and their orientation (OpenEXR lat-long)."""
from __future__ import annotations

import math

import mitsuba as mi
import numpy as np
import OpenEXR
import pytest
from pxr import Gf, UsdLux

from pipeline.scenes.converted import EnvironmentData
from pipeline.scenes.mitsuba import build_scene
from pipeline.scenes.usd import convert_stage
from tests.scenes.stage_builders import new_stage

PATH = {"type": "path", "max_depth": 2}


def shapes(scene) -> dict:
    return {s.id(): s for s in scene.shapes()}


def test_disk_and_cylinder_lights():
    stage = new_stage()
    disk = UsdLux.DiskLight.Define(stage, "/World/Disk")
    disk.AddTranslateOp().Set(Gf.Vec3d(0, 3, 0))
    disk.AddRotateXOp().Set(-90.0)  # emits down
    disk.CreateRadiusAttr(0.5)
    disk.CreateIntensityAttr(2.0)
    disk.CreateNormalizeAttr(True)
    tube = UsdLux.CylinderLight.Define(stage, "/World/Tube")
    tube.CreateLengthAttr(2.0)
    tube.CreateRadiusAttr(0.1)
    tube.CreateIntensityAttr(5.0)
    tube.CreateEnableColorTemperatureAttr(True)
    tube.CreateColorTemperatureAttr(3000.0)
    conv = convert_stage(stage)
    assert conv.warnings == []
    d = conv.scene_dict
    np.testing.assert_allclose(d["World_Disk"]["emitter"]["radiance"]["value"], [2.0 / (math.pi * 0.25)] * 3)
    np.testing.assert_allclose(d["World_Tube"]["emitter"]["radiance"]["value"],
                               5.0 * np.array(UsdLux.BlackbodyTemperatureAsRgb(3000.0)), rtol=1e-6)
    scene = build_scene(conv, 8, 8, PATH)
    s = shapes(scene)
    ps = s["World_Disk"].sample_position(0.0, mi.Point2f(0.3, 0.6))
    np.testing.assert_allclose(np.array(ps.n).ravel(), [0, -1, 0], atol=1e-6)
    assert s["World_Disk"].surface_area()[0] == pytest.approx(math.pi * 0.25, rel=1e-5)
    assert s["World_Tube"].surface_area()[0] == pytest.approx(2 * math.pi * 0.1 * 2.0, rel=1e-5)
    lo, hi = np.array(s["World_Tube"].bbox().min), np.array(s["World_Tube"].bbox().max)
    np.testing.assert_allclose(hi - lo, [2.0, 0.2, 0.2], atol=1e-4)  # along X, like UsdLux


@pytest.mark.parametrize("normalize", [False, True])
def test_distant_light_direction_and_irradiance(normalize):
    stage = new_stage("Z")
    sun = UsdLux.DistantLight.Define(stage, "/World/Sun")
    sun.AddRotateXOp().Set(30.0)  # -Z tilted towards -Y (stage) -> Mitsuba +Z component
    sun.CreateIntensityAttr(1000.0)
    sun.CreateAngleAttr(1.0)
    sun.CreateNormalizeAttr(normalize)
    entry = convert_stage(stage).scene_dict["World_Sun"]
    stage_dir = np.array([0.0, math.sin(math.radians(30.0)), -math.cos(math.radians(30.0))])
    np.testing.assert_allclose(entry["direction"], [stage_dir[0], stage_dir[2], -stage_dir[1]], atol=1e-6)
    solid_angle = 2 * math.pi * (1 - math.cos(math.radians(0.5)))
    expected = 1000.0 if normalize else 1000.0 * solid_angle
    np.testing.assert_allclose(entry["irradiance"]["value"], [expected] * 3, rtol=1e-6)


def write_exr(path, rgb: np.ndarray) -> None:
    channels = {c: np.ascontiguousarray(rgb[..., i], dtype=np.float32) for i, c in enumerate("RGB")}
    with OpenEXR.File({"compression": OpenEXR.ZIP_COMPRESSION, "type": OpenEXR.scanlineimage},
                      channels) as f:
        f.write(str(path))


def env_radiance(scene, direction) -> float:
    """Environment radiance seen along ``direction`` (a ray leaving the scene that way)."""
    si = mi.SurfaceInteraction3f()
    si.wi = -mi.Vector3f(*direction)
    return float(np.array(scene.environment().eval(si)).ravel()[0])


@pytest.mark.parametrize("kind, up", [("DomeLight", "Y"), ("DomeLight_1", "Z")])
def test_dome_texture_orientation(tmp_path, kind, up):
    """A lat-long map bright only at longitude +90 degrees (u = 0.25) lights +X (OpenEXR)."""
    rgb = np.full((16, 32, 3), 0.01, np.float32)
    rgb[6:10, 7:9] = 5.0  # u in [7/32, 9/32], around the horizon
    write_exr(tmp_path / "sky.exr", rgb)
    stage = new_stage(up, path=str(tmp_path / "scene.usda"))
    dome = getattr(UsdLux, kind).Define(stage, "/World/Sky")
    dome.CreateTextureFileAttr("./sky.exr")
    dome.CreateIntensityAttr(2.0)
    dome.CreateColorAttr(Gf.Vec3f(1.0, 0.5, 0.25))
    if kind == "DomeLight_1":
        dome.CreatePoleAxisAttr("scene")
    stage.Save()
    conv = convert_stage(stage)
    env = conv.scene_dict["World_Sky"]
    assert isinstance(env, EnvironmentData) and env.scale == 2.0 and env.color == (1.0, 0.5, 0.25)
    scene = build_scene(conv, 8, 8, PATH)
    assert env_radiance(scene, [1, 0, 0]) == pytest.approx(2.0 * 5.0, rel=0.05)
    for other in ([-1, 0, 0], [0, 0, 1], [0, 0, -1], [0, 1, 0]):
        assert env_radiance(scene, other) < 0.1
