"""Built-in ``kitchen``: a closed 4 x 2.7 x 4 m room (Y up, metres; x and z in [-2, 2], floor
y = 0) with wooden base and wall cabinets, brushed-steel worktops, a tiled backsplash, an
island, and rough conductors on it (copper pot, chrome kettle, cast-iron pan, steel pendant
shades). Lit by a ceiling RectLight, a warm 3000 K CylinderLight under the wall cabinets and two
pendant bulbs: glossy reflections of rough metals. Slots: floor, walls, ceiling, cabinets,
steel, backsplash, copper, chrome, cast_iron."""
from __future__ import annotations

from pathlib import Path

from pxr import Gf, UsdGeom, UsdLux

from pipeline.scenes import procedural
from pipeline.scenes.library import authoring as a

HALF, HEIGHT = 2.0, 2.7


def _looks(stage, directory: Path) -> dict:
    return {
        "floor": a.textured(stage, directory, "floor", procedural.tiles(
            (0.55, 0.5, 0.45), (0.25, 0.23, 0.2), 0.4, 0.005, 0.1, 0.3, 0.9, seed=31), True),
        "walls": a.material(stage, "walls", (0.8, 0.78, 0.72), 0.85),
        "ceiling": a.material(stage, "ceiling", (0.85, 0.85, 0.85), 0.95),
        "cabinets": a.textured(stage, directory, "cabinets", procedural.wood(
            (0.62, 0.45, 0.3), 0.7, 0.015, 0.45, seed=32)),
        "steel": a.material(stage, "steel", (0.75, 0.75, 0.77), 0.3, metallic=1.0),
        "backsplash": a.textured(stage, directory, "backsplash", procedural.tiles(
            (0.2, 0.35, 0.45), (0.8, 0.8, 0.78), 0.1, 0.003, 0.1, 0.05, 0.8, seed=33), True),
        "copper": a.material(stage, "copper", (0.95, 0.64, 0.54), 0.25, metallic=1.0),
        "chrome": a.material(stage, "chrome", (0.9, 0.9, 0.92), 0.05, metallic=1.0),
        "cast_iron": a.material(stage, "cast_iron", (0.3, 0.3, 0.3), 0.6, metallic=1.0),
    }


def _counters(stage, looks: dict) -> None:
    a.xform(stage, "/World/Counter")
    a.box(stage, "/World/Counter/Base", (-0.3, 0.43, -1.7), (3.0, 0.86, 0.6), looks["cabinets"])
    a.box(stage, "/World/Counter/Top", (-0.3, 0.88, -1.68), (3.04, 0.04, 0.64), looks["steel"])
    a.box(stage, "/World/Counter/Backsplash", (-0.3, 1.2, -HALF + 0.005), (3.0, 0.6, 0.01),
          looks["backsplash"], faces=("+z",))
    a.box(stage, "/World/Counter/WallCabinets", (-0.3, 1.85, -1.82), (3.0, 0.7, 0.36), looks["cabinets"])
    a.xform(stage, "/World/Island", (0.0, 0.0, 0.3))
    a.box(stage, "/World/Island/Base", (0.0, 0.43, 0.0), (1.6, 0.86, 0.8), looks["cabinets"])
    a.box(stage, "/World/Island/Top", (0.0, 0.88, 0.0), (1.7, 0.04, 0.9), looks["steel"])


def _cookware(stage, looks: dict) -> None:
    a.xform(stage, "/World/Pot", (-0.9, 0.9, -1.65))
    a.gprim(stage, UsdGeom.Cylinder, "/World/Pot/Body", looks["copper"], (0.0, 0.08, 0.0),
            radius=0.13, height=0.16, axis="Y")
    a.gprim(stage, UsdGeom.Capsule, "/World/Pot/Handle", looks["copper"], (0.2, 0.13, 0.0),
            radius=0.012, height=0.14, axis="X")
    a.xform(stage, "/World/Kettle", (0.35, 0.9, 0.35))
    a.gprim(stage, UsdGeom.Sphere, "/World/Kettle/Body", looks["chrome"], (0.0, 0.11, 0.0), radius=0.11)
    a.gprim(stage, UsdGeom.Cone, "/World/Kettle/Spout", looks["chrome"], (0.12, 0.14, 0.0),
            radius=0.025, height=0.12, axis="X")
    a.xform(stage, "/World/Pan", (-0.35, 0.9, 0.2))
    a.gprim(stage, UsdGeom.Cylinder, "/World/Pan/Body", looks["cast_iron"], (0.0, 0.02, 0.0),
            radius=0.14, height=0.04, axis="Y")


def _lights_and_camera(stage, looks: dict) -> None:
    light = UsdLux.RectLight.Define(stage, "/World/CeilingLight")
    light.AddTranslateOp().Set(Gf.Vec3d(0.0, HEIGHT - 0.02, 0.5))
    light.AddRotateXOp().Set(-90.0)
    light.CreateWidthAttr(1.0)
    light.CreateHeightAttr(0.6)
    light.CreateIntensityAttr(8.0)
    strip = UsdLux.CylinderLight.Define(stage, "/World/CabinetStrip")
    strip.AddTranslateOp().Set(Gf.Vec3d(-0.3, 1.47, -1.7))
    strip.CreateLengthAttr(2.6)
    strip.CreateRadiusAttr(0.012)
    strip.CreateIntensityAttr(15.0)
    strip.CreateEnableColorTemperatureAttr(True)
    strip.CreateColorTemperatureAttr(3000.0)
    for i, x in enumerate((-0.45, 0.45)):
        path = f"/World/Pendant{i}"
        a.xform(stage, path, (x, 1.75, 0.3))
        a.gprim(stage, UsdGeom.Cone, f"{path}/Shade", looks["steel"], (0.0, 0.1, 0.0), radius=0.16,
                height=0.2, axis="Y")
        bulb = UsdLux.SphereLight.Define(stage, f"{path}/Bulb")
        bulb.AddTranslateOp().Set(Gf.Vec3d(0.0, -0.04, 0.0))
        bulb.CreateRadiusAttr(0.03)
        bulb.CreateIntensityAttr(80.0)
    a.camera(stage, "/World/Camera", (1.6, 1.6, 1.8), (-0.3, 0.9, -1.2))


def author_kitchen(directory: str | Path) -> Path:
    """Write the kitchen into ``directory`` (scene.usda and textures/); deterministic."""
    stage = a.new_stage()
    looks = _looks(stage, Path(directory))
    a.closed_room(stage, HALF, HALF, HEIGHT, looks["floor"], looks["walls"], looks["ceiling"])
    _counters(stage, looks)
    _cookware(stage, looks)
    _lights_and_camera(stage, looks)
    return a.save(stage, Path(directory))
