"""A small test room for pruning: 4 x 3 x 4 m (x, z in [-2, 2], floor y = 0), a 1 m box at
the centre and a ceiling RectLight, built once per session."""
from __future__ import annotations

import pytest
from pxr import Gf, UsdLux

ROOM_HALF, ROOM_HEIGHT = 2.0, 3.0


@pytest.fixture(scope="session")
def room():
    """(ConvertedScene, Mitsuba scene 16 x 16, path tracer) of the test room."""
    from pipeline.scenes import build_scene
    from pipeline.scenes.library import authoring as a
    from pipeline.scenes.usd import convert_stage

    stage = a.new_stage()
    walls = a.material(stage, "walls", (0.7, 0.7, 0.7), 0.9)
    a.box(stage, "/World/Room", (0.0, ROOM_HEIGHT / 2, 0.0), (2 * ROOM_HALF, ROOM_HEIGHT, 2 * ROOM_HALF),
          walls, inward=True)
    a.box(stage, "/World/Block", (0.0, 0.5, 0.0), (1.0, 1.0, 1.0), a.material(stage, "block", (0.6, 0.3, 0.2)))
    light = UsdLux.RectLight.Define(stage, "/World/Light")
    light.AddTranslateOp().Set(Gf.Vec3d(0.0, ROOM_HEIGHT - 0.01, 0.0))
    light.AddRotateXOp().Set(-90.0)
    light.CreateWidthAttr(1.0)
    light.CreateHeightAttr(1.0)
    light.CreateIntensityAttr(8.0)
    conv = convert_stage(stage)
    return conv, build_scene(conv, 16, 16, {"type": "path", "max_depth": 4})
