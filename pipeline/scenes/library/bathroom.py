"""Built-in ``bathroom``: a closed 3 x 2.5 x 2.6 m room (Y up, metres; x in [-1.5, 1.5],
z in [-1.3, 1.3], floor y = 0) with glossy tiled floor and walls, a bathtub, a vanity with a
porcelain basin, a mirror above it, chrome taps and towel rail, a towel, three small very bright
bulbs over the mirror and a small ceiling downlight: glossy multi-bounce paths from tiny
sources (fireflies). Slots: floor_tiles, wall_tiles, ceiling, porcelain, vanity, mirror,
chrome, towel."""
from __future__ import annotations

from pathlib import Path

from pxr import Gf, UsdGeom, UsdLux

from pipeline.scenes import procedural
from pipeline.scenes.library import authoring as a

HALF_X, HEIGHT, HALF_Z = 1.5, 2.5, 1.3
BULB_RADIUS, BULB_INTENSITY = 0.03, 100.0
DOWNLIGHT_RADIUS, DOWNLIGHT_INTENSITY = 0.08, 60.0


def _looks(stage, directory: Path) -> dict:
    return {
        "floor_tiles": a.textured(stage, directory, "floor_tiles", procedural.tiles(
            (0.35, 0.36, 0.38), (0.15, 0.15, 0.15), 0.3, 0.006, 0.08, 0.12, 0.8, seed=21), True),
        "wall_tiles": a.textured(stage, directory, "wall_tiles", procedural.tiles(
            (0.85, 0.87, 0.86), (0.55, 0.55, 0.52), 0.15, 0.003, 0.04, 0.05, 0.8, seed=22), True),
        "ceiling": a.material(stage, "ceiling", (0.85, 0.85, 0.85), 0.95),
        "porcelain": a.material(stage, "porcelain", (0.9, 0.9, 0.88), 0.2, clearcoat=1.0,
                                clearcoatRoughness=0.02),
        "vanity": a.textured(stage, directory, "vanity", procedural.wood(
            (0.55, 0.38, 0.24), 0.65, 0.02, 0.35, seed=23)),
        "mirror": a.material(stage, "mirror", (0.95, 0.95, 0.95), 0.01, metallic=1.0),
        "chrome": a.material(stage, "chrome", (0.9, 0.9, 0.92), 0.08, metallic=1.0),
        "towel": a.textured(stage, directory, "towel", procedural.fabric(
            (0.2, 0.45, 0.5), 0.004, 0.35, 0.95, seed=24)),
    }


def _fixtures(stage, looks: dict) -> None:
    a.xform(stage, "/World/Bathtub", (-0.7, 0.0, -0.93))
    a.box(stage, "/World/Bathtub/Shell", (0.0, 0.28, 0.0), (1.6, 0.56, 0.72), looks["porcelain"])
    a.gprim(stage, UsdGeom.Cylinder, "/World/Bathtub/Spout", looks["chrome"], (-0.7, 0.7, -0.3),
            radius=0.02, height=0.25, axis="Y")
    a.xform(stage, "/World/Vanity", (0.8, 0.0, -1.05))
    a.box(stage, "/World/Vanity/Cabinet", (0.0, 0.4, 0.0), (0.8, 0.8, 0.5), looks["vanity"])
    a.box(stage, "/World/Vanity/Basin", (0.0, 0.82, 0.0), (0.7, 0.04, 0.45), looks["porcelain"])
    a.gprim(stage, UsdGeom.Cylinder, "/World/Vanity/Tap", looks["chrome"], (0.0, 0.92, -0.17),
            radius=0.015, height=0.16, axis="Y")
    a.gprim(stage, UsdGeom.Sphere, "/World/Vanity/TapHead", looks["chrome"], (0.0, 1.0, -0.17),
            radius=0.025)
    a.box(stage, "/World/Mirror", (0.8, 1.5, -HALF_Z + 0.01), (0.7, 0.8, 0.01), looks["mirror"],
          faces=("+z",))
    a.gprim(stage, UsdGeom.Cylinder, "/World/TowelRail", looks["chrome"], (HALF_X - 0.08, 1.1, 0.2),
            radius=0.012, height=0.6, axis="Z")
    a.box(stage, "/World/Towel", (HALF_X - 0.1, 0.85, 0.2), (0.03, 0.5, 0.5), looks["towel"])


def _lights_and_camera(stage) -> None:
    for i, x in enumerate((0.55, 0.8, 1.05)):
        bulb = UsdLux.SphereLight.Define(stage, f"/World/Bulb{i}")
        bulb.AddTranslateOp().Set(Gf.Vec3d(x, 2.0, -HALF_Z + 0.08))
        bulb.CreateRadiusAttr(BULB_RADIUS)
        bulb.CreateIntensityAttr(BULB_INTENSITY)
        bulb.CreateColorAttr(Gf.Vec3f(1.0, 0.92, 0.8))
    down = UsdLux.DiskLight.Define(stage, "/World/Downlight")
    down.AddTranslateOp().Set(Gf.Vec3d(-0.4, HEIGHT - 0.01, 0.2))
    down.AddRotateXOp().Set(-90.0)
    down.CreateRadiusAttr(DOWNLIGHT_RADIUS)
    down.CreateIntensityAttr(DOWNLIGHT_INTENSITY)
    a.camera(stage, "/World/Camera", (-0.9, 1.6, 1.1), (0.5, 1.0, -1.0), focal=20.0)


def author_bathroom(directory: str | Path) -> Path:
    """Write the bathroom into ``directory`` (scene.usda and textures/); deterministic."""
    stage = a.new_stage()
    looks = _looks(stage, Path(directory))
    a.closed_room(stage, HALF_X, HALF_Z, HEIGHT, looks["floor_tiles"], looks["wall_tiles"], looks["ceiling"])
    _fixtures(stage, looks)
    _lights_and_camera(stage)
    return a.save(stage, Path(directory))
