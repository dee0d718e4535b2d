"""In-place perturbation of a built scene: traverse keys, equality with a rebuild, restoration of
whatever a previous perturbation changed, every material family, environments, transforms,
lights and the errors that name what is missing."""
from __future__ import annotations

import dataclasses

import mitsuba as mi
import numpy as np
import pytest
from pxr import Gf, UsdGeom, UsdLux

from pipeline.perturb import sample_perturbation
from pipeline.scenes import SceneError, apply_perturbation, build_scene, scene_slots
from pipeline.scenes.converted import SceneCamera, SlotMaterial
from pipeline.scenes.environment import pad
from pipeline.scenes.procedural import sky
from pipeline.scenes.slots import principled_prefix
from pipeline.scenes.usd import convert_stage
from schemas.perturbation import Perturbation
from schemas.spec import MATERIAL_FAMILIES, PerturbationSpace
from tests.scenes.stage_builders import add_material, bind, look_at_camera, new_stage, st_quad

PATH = {"type": "path", "max_depth": 6}
CAMERA = {"origin": [-1.0, 1.5, 1.5], "target": [0.0, 0.5, -1.0], "up": [0, 1, 0], "fov_deg": 55.0}
PERTURBATION = Perturbation(
    index=0, seed=7, camera=CAMERA,
    materials={
        "floor": {"family": "metal", "base_color": [0.9, 0.8, 0.7], "roughness": 0.2, "metallic": 1.0},
        "sofa": {"family": "diffuse", "base_color": [0.1, 0.6, 0.2], "roughness": 0.7, "metallic": 0.0},
    })


def updated(p: Perturbation, **update) -> Perturbation:
    """``p`` with fields replaced, validated (plain dicts become models)."""
    return Perturbation.model_validate({**p.model_dump(), **update})


MOVED = updated(PERTURBATION, **{
    "materials": {"walls": {"family": "fabric", "base_color": [0.5, 0.2, 0.2], "thread_period_m": 0.01,
                            "contrast": 0.3, "roughness": 0.9, "texture_seed": 3}},
    "transforms": {"/World/Table": {"rotate_deg": 30.0, "translate": [0.2, 0.0, 0.1]}},
    "lights": {"/World/CeilingLight": {"scale": 0.5, "tint": [1.0, 0.8, 0.6]}},
    "camera": {**CAMERA, "roll_deg": 10.0}})


def render(scene, spp: int = 4) -> np.ndarray:
    return np.array(mi.render(scene, spp=spp, seed=PERTURBATION.seed))


def rebuilt(conv, p: Perturbation):
    """A fresh build whose stage values are replaced by the perturbation's (constant slots)."""
    cam = p.camera
    camera = SceneCamera(tuple(cam.origin), tuple(cam.target), tuple(cam.up), cam.fov_deg, 1.0)
    slots = {k: SlotMaterial(base_color=tuple(m.base_color), roughness=m.roughness, metallic=m.metallic)
             for k, m in p.materials.items()}
    return build_scene(dataclasses.replace(conv, camera=camera, scene_dict={**conv.scene_dict, **slots}),
                       32, 32, PATH)


def test_traverse_keys(living_room):
    scene = build_scene(living_room, 8, 8, PATH)
    params = mi.traverse(scene)
    assert scene_slots(scene) == sorted(living_room.slots)
    for slot in living_room.slots:
        prefix = principled_prefix(slot, living_room.scene_dict[slot])
        for name in ("base_color.data", "base_color.to_uv", "roughness.data", "metallic.data",
                     "spec_trans.value", "eta"):
            assert f"{prefix}.{name}" in params
    assert "sensor.to_world" in params and "sensor.x_fov" in params


def test_update_changes_image_and_equals_rebuild(living_room):
    scene = build_scene(living_room, 32, 32, PATH)
    before = render(scene)
    apply_perturbation(scene, PERTURBATION)
    after = render(scene)
    assert np.abs(after - before).max() > 0.1
    params = mi.traverse(scene)
    assert np.array(params["floor.metallic.data"]).max() == 1.0
    assert params["sensor.x_fov"][0] == pytest.approx(55.0)
    assert np.array_equal(after, render(rebuilt(living_room, PERTURBATION)))


def test_every_change_is_restored_by_the_next_perturbation(living_room):
    used = build_scene(living_room, 16, 16, PATH)
    apply_perturbation(used, MOVED)
    moved = render(used)
    apply_perturbation(used, PERTURBATION)
    fresh = build_scene(living_room, 16, 16, PATH)
    apply_perturbation(fresh, PERTURBATION)
    assert np.abs(moved - render(fresh)).max() > 0.05
    assert np.array_equal(render(used), render(fresh))


def test_roll_rotates_the_up_vector(living_room):
    scene = build_scene(living_room, 8, 8, PATH)
    apply_perturbation(scene, MOVED)
    m = np.array(mi.traverse(scene)["sensor.to_world"].matrix).reshape(4, 4)
    forward, up = m[:3, 2], m[:3, 1]
    level = np.cross(np.cross(forward, [0, 1, 0]), forward)
    cos = up @ level / np.linalg.norm(level)
    assert np.degrees(np.arccos(np.clip(cos, -1, 1))) == pytest.approx(10.0, abs=1e-3)


@pytest.fixture(scope="module")
def swatch():
    """A 1 m quad with UVs in metres facing the camera, lit by a sphere light and a dome."""
    stage = new_stage()
    quad = st_quad(stage, "/World/Swatch", half=0.5)
    bind(quad, add_material(stage, "swatch"))
    look_at_camera(stage, "/World/Camera", (0, 0, 1.2), (0, 0, 0), focal=30.0, v_aperture=36.0)
    lamp = UsdLux.SphereLight.Define(stage, "/World/Lamp")
    lamp.AddTranslateOp().Set(Gf.Vec3d(0.5, 0.5, 1.0))
    lamp.CreateRadiusAttr(0.1)
    lamp.CreateIntensityAttr(30.0)
    dome = UsdLux.DomeLight.Define(stage, "/World/Sky")
    dome.CreateIntensityAttr(0.5)
    inst = UsdGeom.PointInstancer.Define(stage, "/World/Pebbles")
    pebble = UsdGeom.Sphere.Define(stage, "/World/Pebbles/Proto/Pebble")
    pebble.CreateRadiusAttr(0.05)
    inst.CreatePrototypesRel().SetTargets([pebble.GetPath()])
    inst.CreatePositionsAttr([Gf.Vec3f(-0.3, 0.3, 0.05), Gf.Vec3f(0.3, -0.3, 0.05)])
    inst.CreateProtoIndicesAttr([0, 0])
    conv = convert_stage(stage)
    return conv, build_scene(conv, 16, 16, PATH)


def family_sample(family: str):
    space = PerturbationSpace(scene="swatch.usda", hotspots=[[0, 0, 0]],
                              camera_boxes=[{"min": [0, 0, 1], "max": [0, 0, 1]}],
                              materials={"swatch": {"choices": [{"family": family}]}})
    return sample_perturbation(space, 0).materials["swatch"]


def test_every_material_family_renders_distinct_finite_images(swatch):
    conv, scene = swatch
    camera = conv.camera.sample()
    means = {}
    for family in MATERIAL_FAMILIES:
        apply_perturbation(scene, Perturbation(index=0, seed=1, camera=camera,
                                               materials={"swatch": family_sample(family)}))
        img = render(scene, spp=8)
        assert np.all(np.isfinite(img)) and img.max() > 0.0, family
        means[family] = img.reshape(-1, 3)
        texels = mi.traverse(scene)["swatch.base_color.data"].shape[0]
        assert texels == (256 if family in ("wood", "parquet", "tiles", "fabric") else 2), family
    for a in MATERIAL_FAMILIES:
        for b in MATERIAL_FAMILIES:
            if a < b:
                assert np.abs(means[a] - means[b]).mean() > 1e-3, (a, b)


def test_environment_sample_and_exact_restore(swatch):
    conv, scene = swatch
    camera = conv.camera.sample()
    plain = Perturbation(index=0, seed=1, camera=camera)
    apply_perturbation(scene, plain)
    base = render(scene)
    env = {"family": "sky", "rotation_deg": 90.0, "intensity": 2.0, "zenith": [0.1, 0.2, 0.6],
           "horizon": [0.8, 0.8, 0.9], "ground": [0.2, 0.2, 0.2], "sun_elevation_deg": 30.0,
           "sun_azimuth_deg": 0.0, "sun_radiance": 20.0}
    apply_perturbation(scene, updated(plain, environment=env))
    params = mi.traverse(scene)
    expected = pad(sky([0.1, 0.2, 0.6], [0.8, 0.8, 0.9], [0.2, 0.2, 0.2], 30.0, 0.0, 20.0))
    np.testing.assert_allclose(np.array(params["World_Sky.data"]), expected)
    assert params["World_Sky.scale"][0] == pytest.approx(1.0)  # 0.5 (stage) x 2
    assert np.abs(render(scene) - base).max() > 0.01
    apply_perturbation(scene, plain)
    assert np.array_equal(render(scene), base)


def test_transforms_move_meshes_instances_and_lights(swatch):
    conv, scene = swatch
    plain = Perturbation(index=0, seed=1, camera=conv.camera.sample())
    moved = updated(plain, **{"transforms": {
        "/World/Swatch": {"rotate_deg": 90.0, "translate": [0.0, 0.0, -1.0]},
        "/World/Pebbles": {"rotate_deg": 0.0, "translate": [1.0, 0.0, 0.0]},
        "/World/Lamp": {"rotate_deg": 0.0, "translate": [0.0, 2.0, 0.0]}},
        "lights": {"/World/Lamp": {"scale": 0.0}}})
    apply_perturbation(scene, moved)
    params = mi.traverse(scene)
    quad = np.array(params["World_Swatch.vertex_positions"]).reshape(-1, 3)
    np.testing.assert_allclose(quad[:, 0], 0.0, atol=1e-6)  # the quad now faces +X ...
    np.testing.assert_allclose(quad[:, 2].min(), -1.5, atol=1e-6)  # ... and moved back 1 m
    instances = [k for k in params.keys() if k.startswith("World_Pebbles") and k.endswith("to_world")]
    shifts = sorted(float(np.array(params[k].matrix).reshape(4, 4)[0, 3]) for k in instances)
    np.testing.assert_allclose(shifts, [0.7, 1.3], atol=1e-6)
    assert np.array(params["World_Lamp.emitter.radiance.value"]).max() == 0.0
    apply_perturbation(scene, plain)
    params = mi.traverse(scene)
    np.testing.assert_allclose(np.array(params["World_Swatch.vertex_positions"]).reshape(-1, 3),
                               conv.scene_dict["World_Swatch"].positions)
    assert np.array(params["World_Lamp.emitter.radiance.value"]).max() > 0.0


@pytest.mark.parametrize("update, message", [
    ({"materials": {"curtains": PERTURBATION.materials["sofa"].model_dump()}}, r"curtains.*'floor'"),
    ({"camera": {**CAMERA, "up": [2.0, -2.0, -5.0]}}, "degenerate camera"),
    ({"transforms": {"/World/Nope": {"rotate_deg": 1.0, "translate": [0, 0, 0]}}}, r"transforms: .*Nope"),
    ({"lights": {"/World/Sofa": {"scale": 1.0}}}, r"lights: \['/World/Sofa'\] are not lights"),
    ({"environment": {"family": "scene", "rotation_deg": 0.0, "intensity": 1.0}}, "no DomeLight"),
])
def test_invalid_perturbation_is_refused_and_changes_nothing(living_room, update, message):
    scene = build_scene(living_room, 8, 8, PATH)
    apply_perturbation(scene, PERTURBATION)
    before = render(scene, spp=1)
    with pytest.raises(SceneError, match=message):
        apply_perturbation(scene, updated(PERTURBATION, **update))
    assert np.array_equal(render(scene, spp=1), before)


def test_foreign_scene_is_refused():
    scene = mi.load_dict({"type": "scene", "sensor": {"type": "perspective"}})
    with pytest.raises(SceneError, match="not built by pipeline.scenes.build_scene"):
        apply_perturbation(scene, PERTURBATION)
