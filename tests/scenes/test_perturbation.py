"""In-place perturbation of a built scene: traverse keys, effect and equality with a rebuild."""
from __future__ import annotations

import dataclasses

import mitsuba as mi
import numpy as np
import pytest

from pipeline.scenes import SceneError, apply_perturbation, build_scene, scene_slots
from pipeline.scenes.converted import SceneCamera
from pipeline.scenes.usd_material import principled
from schemas.perturbation import Perturbation

PATH = {"type": "path", "max_depth": 6}
PERTURBATION = Perturbation(
    index=0, seed=7,
    camera={"origin": [-1.0, 1.5, 1.5], "target": [0.0, 0.5, -1.0], "up": [0, 1, 0], "fov_deg": 55.0},
    materials={
        "floor": {"family": "metal", "base_color": [0.9, 0.8, 0.7], "roughness": 0.2, "metallic": 1.0},
        "sofa": {"family": "diffuse", "base_color": [0.1, 0.6, 0.2], "roughness": 0.7, "metallic": 0.0},
    })


def render(scene) -> np.ndarray:
    return np.array(mi.render(scene, spp=4, seed=PERTURBATION.seed))


def rebuilt(conv, p: Perturbation):
    """A fresh build whose stage values are replaced by the perturbation's."""
    cam = p.camera
    camera = SceneCamera(tuple(cam.origin), tuple(cam.target), tuple(cam.up), cam.fov_deg, 1.0)
    bsdfs = {k: principled(m.base_color, m.metallic, m.roughness) for k, m in p.materials.items()}
    conv = dataclasses.replace(conv, camera=camera, scene_dict={**conv.scene_dict, **bsdfs})
    return build_scene(conv, 32, 32, PATH)


def test_traverse_keys(living_room):
    params = mi.traverse(build_scene(living_room, 8, 8, PATH))
    assert scene_slots(params) == sorted(living_room.slots)
    for slot in living_room.slots:
        for name in ("base_color", "metallic", "roughness"):
            assert f"{slot}.{name}.value" in params
    assert "sensor.to_world" in params and "sensor.x_fov" in params


def test_update_changes_image_and_equals_rebuild(living_room):
    scene = build_scene(living_room, 32, 32, PATH)
    before = render(scene)
    apply_perturbation(scene, PERTURBATION)
    after = render(scene)
    assert np.abs(after - before).max() > 0.1
    params = mi.traverse(scene)
    assert params["floor.metallic.value"][0] == 1.0
    assert params["sensor.x_fov"][0] == pytest.approx(55.0)
    assert np.array_equal(after, render(rebuilt(living_room, PERTURBATION)))


def test_unknown_slot_is_refused(living_room):
    scene = build_scene(living_room, 8, 8, PATH)
    bad = PERTURBATION.model_copy(update={"materials": {"curtains": PERTURBATION.materials["sofa"]}})
    with pytest.raises(SceneError, match=r"curtains.*'floor'"):
        apply_perturbation(scene, bad)


def test_degenerate_camera_is_refused(living_room):
    scene = build_scene(living_room, 8, 8, PATH)
    cam = PERTURBATION.camera.model_copy(update={"target": [0.0, 0.5, -1.0], "up": [2.0, -2.0, -5.0]})
    with pytest.raises(SceneError, match="degenerate camera"):
        apply_perturbation(scene, PERTURBATION.model_copy(update={"camera": cam}))
