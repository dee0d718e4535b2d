"""The built-in living room: cache, content, defaults and a tiny render."""
from __future__ import annotations

import mitsuba as mi
import numpy as np

from pipeline.scenes import build_scene
from pipeline.scenes.library import DEFAULT_SPACES, builtin_scene_path
from pipeline.scenes.library.living_room import HALF_WIDTH, HEIGHT, author_living_room
from pipeline.scenes.converted import MeshData
from schemas.spec import PerturbationSpace

REQUIRED_SLOTS = {"floor", "walls", "sofa", "table", "metal_object"}


def test_builtin_path_is_cached_and_deterministic(tmp_path, scene_cache):
    first, second = builtin_scene_path("living_room"), builtin_scene_path("living_room")
    assert first == second and str(first).startswith(scene_cache)
    assert sorted(p.name for p in first.parent.iterdir()) == [first.name]  # no temp files left
    author_living_room(tmp_path / "again.usda")
    assert (tmp_path / "again.usda").read_bytes() == first.read_bytes()


def test_converts_without_warnings(living_room):
    assert living_room.warnings == []
    assert REQUIRED_SLOTS <= set(living_room.slots)
    assert (living_room.up_axis, living_room.meters_per_unit) == ("Y", 1.0)
    assert living_room.camera is not None
    lights = [v for v in living_room.scene_dict.values() if isinstance(v, dict) and "emitter" in v]
    assert len(lights) == 1
    ngons = living_room.scene_dict["World_Pouf_Body"]
    assert isinstance(ngons, MeshData) and len(ngons.faces) == 2 * 6 + 8 * 2


def test_default_space_is_valid_and_inside_the_room():
    space = PerturbationSpace(scene="living_room", **DEFAULT_SPACES["living_room"])
    lo, hi = np.array([-HALF_WIDTH, 0, -HALF_WIDTH]), np.array([HALF_WIDTH, HEIGHT, HALF_WIDTH])
    for point in [*space.hotspots, *(b.min for b in space.camera_boxes),
                  *(b.max for b in space.camera_boxes)]:
        assert np.all(lo < point) and np.all(point < hi)


def test_renders_neither_black_nor_blown_out(living_room):
    scene = build_scene(living_room, 32, 32, {"type": "path", "max_depth": 6})
    img = np.array(mi.render(scene, spp=1, seed=0))
    assert img.shape == (32, 32, 3) and np.all(np.isfinite(img))
    assert 0.1 < img.mean() < 0.5
    assert np.mean(img.max(axis=2) >= 1.0) < 0.05
