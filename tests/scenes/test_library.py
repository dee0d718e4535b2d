"""The built-in scene library: authored deterministically into the cache, converted without
warnings, rendered finite and neither black nor blown out; every shipped space fits its scene."""
from __future__ import annotations

import mitsuba as mi
import numpy as np
import pytest

from pipeline.scenes import build_scene, load_scene
from pipeline.scenes.check import check_space
from pipeline.scenes.framing import scene_bounds
from pipeline.scenes.library import BUILTIN_SCENES, builtin_scene_path
from pipeline.scenes.library.living_room import author_living_room
from schemas.io import load
from schemas.spec import PerturbationSpace
from tests.conftest import REPO

SCENES = sorted(BUILTIN_SCENES)


@pytest.fixture(scope="module")
def converted():
    return {name: load_scene(name) for name in SCENES}


def test_builtin_scene_is_cached_and_deterministic(tmp_path, scene_cache):
    first, second = builtin_scene_path("living_room"), builtin_scene_path("living_room")
    assert first == second and str(first).startswith(scene_cache)
    assert first.name == "scene.usda" and first.parent.name.startswith("living_room-")
    assert not [p for p in first.parent.parent.iterdir() if p.name.startswith(".")]  # no temp dirs
    author_living_room(tmp_path)
    assert (tmp_path / "scene.usda").read_bytes() == first.read_bytes()
    pngs = sorted(p.name for p in (first.parent / "textures").iterdir())
    assert pngs == sorted(p.name for p in (tmp_path / "textures").iterdir()) and len(pngs) >= 4
    for name in pngs:
        assert (tmp_path / "textures" / name).read_bytes() == (first.parent / "textures" / name).read_bytes()


def test_five_scenes_with_different_transport(converted):
    assert len(SCENES) >= 5
    kinds = {name: {type(v).__name__ if not isinstance(v, dict) else v["type"]
                    for v in conv.scene_dict.values()} for name, conv in converted.items()}
    assert "EnvironmentData" in kinds["courtyard"] and "directional" in kinds["courtyard"]
    assert "InstancesData" in kinds["courtyard"] and converted["courtyard"].up_axis == "Z"
    assert any(converted["glass_still_life"].scene_dict[s].spec_trans == 1.0
               for s in converted["glass_still_life"].slots)
    assert "sphere" in kinds["bathroom"] and "cylinder" in kinds["kitchen"]
    metals = [s for s in converted["kitchen"].slots if converted["kitchen"].scene_dict[s].metallic == 1.0]
    assert len(metals) >= 4


@pytest.mark.parametrize("name", SCENES)
def test_scene_converts_without_warnings_and_renders(converted, name):
    conv = converted[name]
    assert conv.warnings == [] and conv.unsupported == {} and conv.camera is not None
    scene = build_scene(conv, 24, 16, {"type": "path", "max_depth": 6})
    img = np.array(mi.render(scene, spp=4, seed=1))
    assert img.shape == (16, 24, 3) and np.all(np.isfinite(img))
    assert 0.03 < img.mean() < 1.5
    assert np.mean(img.max(axis=2) >= 1.0) < 0.35


@pytest.mark.parametrize("name", SCENES)
def test_shipped_space_fits_its_scene(converted, name):
    space = load(REPO / "configs" / "perturbations" / f"{name}.yaml")
    assert isinstance(space, PerturbationSpace) and space.scene == name
    conv = converted[name]
    check_space(space, conv)
    lo, hi = scene_bounds(conv)
    for point in [*space.hotspots, *(b.min for b in space.camera_boxes), *(b.max for b in space.camera_boxes)]:
        assert np.all(lo - 1e-6 <= point) and np.all(point <= hi + 1e-6), (name, point)
