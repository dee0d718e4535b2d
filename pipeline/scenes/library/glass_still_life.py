"""Built-in ``glass_still_life``: a table (y = 0.75 m, Y up, metres) against a wall, carrying
dielectrics (UsdPreviewSurface opacity 0 with an ior: a glass sphere, a tumbler, a tinted cube,
a triangular prism, a water-like cylinder of ior 1.33) next to a diffuse orange and a fabric
runner, lit by one small bright SphereLight and a dim constant DomeLight: caustics and
specular chains. Slots: floor, wall, table, runner, glass, tinted_glass, water, orange."""
from __future__ import annotations

from pathlib import Path

from pxr import Gf, UsdGeom, UsdLux

from pipeline.scenes import procedural
from pipeline.scenes.library import authoring as a

TABLE_Y = 0.75
LAMP_POSITION, LAMP_RADIUS, LAMP_INTENSITY = (-0.7, 1.6, 0.5), 0.04, 900.0


def _looks(stage, directory: Path) -> dict:
    return {
        "floor": a.material(stage, "floor", (0.3, 0.3, 0.3), 0.8),
        "wall": a.material(stage, "wall", (0.7, 0.7, 0.68), 0.9),
        "table": a.textured(stage, directory, "table", procedural.wood((0.45, 0.3, 0.18), 0.6, 0.02, 0.35, 51)),
        "runner": a.textured(stage, directory, "runner", procedural.fabric((0.8, 0.78, 0.7), 0.004, 0.2, 0.9, 52)),
        "glass": a.material(stage, "glass", (1.0, 1.0, 1.0), 0.0, opacity=0.0, ior=1.5),
        "tinted_glass": a.material(stage, "tinted_glass", (0.55, 0.85, 0.6), 0.02, opacity=0.0, ior=1.52),
        "water": a.material(stage, "water", (0.95, 0.97, 1.0), 0.0, opacity=0.0, ior=1.33),
        "orange": a.material(stage, "orange", (0.8, 0.3, 0.05), 0.6),
    }


def _room_and_table(stage, looks: dict) -> None:
    a.xform(stage, "/World/Room")
    a.box(stage, "/World/Room/Floor", (0.0, -0.01, 0.0), (6.0, 0.02, 6.0), looks["floor"], faces=("+y",))
    a.box(stage, "/World/Room/Wall", (0.0, 1.5, -1.0), (6.0, 3.0, 0.02), looks["wall"], faces=("+z",))
    a.xform(stage, "/World/Table")
    a.box(stage, "/World/Table/Top", (0.0, TABLE_Y - 0.02, -0.2), (1.6, 0.04, 1.0), looks["table"])
    for i, (x, z) in enumerate([(-0.75, -0.65), (0.75, -0.65), (-0.75, 0.25), (0.75, 0.25)]):
        a.box(stage, f"/World/Table/Leg{i}", (x, (TABLE_Y - 0.04) / 2, z), (0.05, TABLE_Y - 0.04, 0.05),
              looks["table"])
    a.box(stage, "/World/Table/Runner", (0.0, TABLE_Y + 0.001, -0.2), (1.2, 0.002, 0.35), looks["runner"],
          faces=("+y",))


def _prism(stage, path: str, mat) -> None:
    """Triangular glass prism lying on the table, 0.2 m long."""
    tri = [(0.0, 0.0), (0.08, 0.0), (0.04, 0.07)]
    points = [(x, y, z) for z in (-0.1, 0.1) for x, y in tri]
    faces = [[0, 2, 1], [3, 4, 5], [0, 1, 4, 3], [1, 2, 5, 4], [2, 0, 3, 5]]
    a.mesh(stage, path, points, faces, mat)


def _objects(stage, looks: dict) -> None:
    y = TABLE_Y + 0.002
    a.xform(stage, "/World/StillLife", (0.0, y, -0.2))
    a.gprim(stage, UsdGeom.Sphere, "/World/StillLife/Ball", looks["glass"], (-0.3, 0.08, 0.05), radius=0.08)
    a.gprim(stage, UsdGeom.Cylinder_1, "/World/StillLife/Tumbler", looks["glass"], (0.0, 0.06, -0.05),
            radiusBottom=0.03, radiusTop=0.04, height=0.12, axis="Y")
    a.gprim(stage, UsdGeom.Cylinder, "/World/StillLife/Water", looks["water"], (0.18, 0.05, 0.1),
            radius=0.035, height=0.1, axis="Y")
    cube = a.gprim(stage, UsdGeom.Cube, "/World/StillLife/Cube", looks["tinted_glass"], (0.33, 0.05, -0.12),
                   size=0.1)
    cube.AddRotateYOp().Set(30.0)
    a.xform(stage, "/World/StillLife/PrismXf", (-0.1, 0.0, 0.15), rotate_y=-35.0)
    _prism(stage, "/World/StillLife/PrismXf/Prism", looks["tinted_glass"])
    a.gprim(stage, UsdGeom.Sphere, "/World/StillLife/Orange", looks["orange"], (0.5, 0.045, 0.12), radius=0.045)


def _lights_and_camera(stage) -> None:
    lamp = UsdLux.SphereLight.Define(stage, "/World/Lamp")
    lamp.AddTranslateOp().Set(Gf.Vec3d(*LAMP_POSITION))
    lamp.CreateRadiusAttr(LAMP_RADIUS)
    lamp.CreateIntensityAttr(LAMP_INTENSITY)
    lamp.CreateColorAttr(Gf.Vec3f(1.0, 0.95, 0.9))
    dome = UsdLux.DomeLight.Define(stage, "/World/Ambient")
    dome.CreateColorAttr(Gf.Vec3f(0.6, 0.7, 0.9))
    dome.CreateIntensityAttr(0.08)
    a.camera(stage, "/World/Camera", (0.15, 1.1, 0.75), (0.0, TABLE_Y + 0.05, -0.2), focal=35.0)


def author_glass_still_life(directory: str | Path) -> Path:
    """Write the still life into ``directory`` (scene.usda and textures/); deterministic."""
    stage = a.new_stage()
    looks = _looks(stage, Path(directory))
    _room_and_table(stage, looks)
    _objects(stage, looks)
    _lights_and_camera(stage)
    return a.save(stage, Path(directory))
