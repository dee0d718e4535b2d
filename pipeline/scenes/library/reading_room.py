"""Built-in ``reading_room``, the scene no library model is trained on: a dim 4 x 2.7 x 5 m room
(Y up, metres; x in [-2, 2], z in [-2.5, 2.5], floor y = 0) lit only through one window in its
-x wall (a 1.4 x 1.2 m opening with mullions) by the sun and sky outside: low-sample light that
arrives mostly after one or more diffuse bounces, a sharp sun patch, and fine geometry the
other scenes lack (a bookshelf of about 100 thin books, a slatted chair, window mullions, a
radiator of thin fins). Slots: floor, walls, ceiling, shelf, books, chair, rug, frame, metal."""
from __future__ import annotations

from pathlib import Path

import numpy as np
from pxr import UsdGeom

from pipeline.scenes import procedural
from pipeline.scenes.library import authoring as a

HALF_X, HEIGHT, HALF_Z = 2.0, 2.7, 2.5
WALL = 0.15  # wall thickness (m)
#: Window opening in the -x wall: z range and y range (m).
WINDOW_Z, WINDOW_Y = (-0.7, 0.7), (0.9, 2.1)
#: Direction towards the sun (Y up), normalised: low, from the -x side, so a patch lands on the floor.
SUN = (-0.75, 0.5, 0.3)
SUN_IRRADIANCE = 12.0
SKY = dict(zenith=(0.1, 0.2, 0.5), horizon=(0.6, 0.65, 0.75), ground=(0.2, 0.19, 0.17),
           sun_elevation_deg=30.0, sun_azimuth_deg=200.0, sun_radiance=0.0)
BOOKS_PER_SHELF, SHELVES = 24, 4


def _looks(stage, directory: Path) -> dict:
    return {
        "floor": a.textured(stage, directory, "floor", procedural.parquet(
            (0.45, 0.3, 0.18), 0.12, 0.9, 0.25, 0.5, seed=61), True),
        "walls": a.material(stage, "walls", (0.72, 0.7, 0.64), 0.9),
        "ceiling": a.material(stage, "ceiling", (0.8, 0.8, 0.78), 0.95),
        "shelf": a.textured(stage, directory, "shelf", procedural.wood((0.35, 0.22, 0.12), 0.6, 0.015, 0.5, 62)),
        "books": a.material(stage, "books", (0.5, 0.2, 0.15), 0.6),
        "chair": a.material(stage, "chair", (0.25, 0.3, 0.2), 0.7),
        "rug": a.textured(stage, directory, "rug", procedural.fabric((0.45, 0.15, 0.12), 0.005, 0.4, 0.95, seed=63)),
        "frame": a.material(stage, "frame", (0.9, 0.9, 0.88), 0.4),
        "metal": a.material(stage, "metal", (0.8, 0.8, 0.82), 0.25, metallic=1.0),
    }


def _shell(stage, looks: dict) -> None:
    """Floor, ceiling, three solid walls and the window wall built around its opening."""
    a.xform(stage, "/World/Room")
    center, size = (0.0, HEIGHT / 2, 0.0), (2 * HALF_X, HEIGHT, 2 * HALF_Z)
    for name, mat, faces in (("Floor", looks["floor"], ("-y",)), ("Walls", looks["walls"], ("+x", "-z", "+z")),
                             ("Ceiling", looks["ceiling"], ("+y",))):
        a.box(stage, f"/World/Room/{name}", center, size, mat, inward=True, faces=faces)
    x = -HALF_X - WALL / 2
    (z0, z1), (y0, y1) = WINDOW_Z, WINDOW_Y
    pieces = {"Below": ((0.0, y0 / 2), (2 * HALF_Z, y0)),
              "Above": ((0.0, (y1 + HEIGHT) / 2), (2 * HALF_Z, HEIGHT - y1)),
              "Left": (((-HALF_Z + z0) / 2, (y0 + y1) / 2), (z0 + HALF_Z, y1 - y0)),
              "Right": (((HALF_Z + z1) / 2, (y0 + y1) / 2), (HALF_Z - z1, y1 - y0))}
    for name, ((zc, yc), (dz, dy)) in pieces.items():
        a.box(stage, f"/World/Room/WindowWall{name}", (x, yc, zc), (WALL, dy, dz), looks["walls"])
    a.xform(stage, "/World/Window")
    bar = 0.04
    for i, z in enumerate(np.linspace(z0, z1, 3)):
        a.box(stage, f"/World/Window/Mullion{i}", (x, (y0 + y1) / 2, float(z)), (bar, y1 - y0, bar), looks["frame"])
    for i, y in enumerate(np.linspace(y0, y1, 4)):
        a.box(stage, f"/World/Window/Transom{i}", (x, float(y), (z0 + z1) / 2), (bar, bar, z1 - z0), looks["frame"])
    a.box(stage, "/World/Window/Sill", (-HALF_X + 0.08, y0 - 0.02, 0.0), (0.2, 0.04, z1 - z0 + 0.2), looks["frame"])


def _bookshelf(stage, looks: dict) -> None:
    """A shelf against the +z wall, its boards full of thin books of varied heights and tints."""
    a.xform(stage, "/World/Bookshelf", (0.6, 0.0, HALF_Z - 0.18))
    width, depth = 1.6, 0.3
    for k in range(SHELVES + 1):
        a.box(stage, f"/World/Bookshelf/Board{k}", (0.0, 0.05 + 0.45 * k, 0.0), (width, 0.025, depth),
              looks["shelf"])
    for side in (-1, 1):
        a.box(stage, f"/World/Bookshelf/Side{'LR'[side > 0]}", (side * width / 2, 0.95, 0.0), (0.025, 1.9, depth),
              looks["shelf"])
    rng = np.random.default_rng(64)
    a.xform(stage, "/World/Bookshelf/Books")
    for k in range(SHELVES):
        xpos = -width / 2 + 0.03
        for j in range(BOOKS_PER_SHELF):
            thick, tall = float(rng.uniform(0.02, 0.05)), float(rng.uniform(0.22, 0.38))
            if xpos + thick > width / 2 - 0.03:
                break
            a.box(stage, f"/World/Bookshelf/Books/B{k}_{j}", (xpos + thick / 2, 0.0625 + 0.45 * k + tall / 2,
                                                              float(rng.uniform(-0.02, 0.02))),
                  (thick * 0.95, tall, 0.22), looks["books"])
            xpos += thick


def _chair(stage, looks: dict) -> None:
    """A chair facing the window: four legs, a seat of slats and a back of thin spindles."""
    a.xform(stage, "/World/Chair", (-0.6, 0.0, 0.6), rotate_y=-60.0)
    for i, (x, z) in enumerate([(-0.2, -0.2), (0.2, -0.2), (-0.2, 0.2), (0.2, 0.2)]):
        a.box(stage, f"/World/Chair/Leg{i}", (x, 0.22, z), (0.035, 0.44, 0.035), looks["chair"])
    for i in range(6):
        a.box(stage, f"/World/Chair/Slat{i}", (-0.2 + 0.08 * i, 0.45, 0.0), (0.06, 0.025, 0.44), looks["chair"])
    for i in range(7):
        a.box(stage, f"/World/Chair/Spindle{i}", (-0.18 + 0.06 * i, 0.72, 0.21), (0.015, 0.52, 0.015),
              looks["chair"])
    a.box(stage, "/World/Chair/Rail", (0.0, 0.99, 0.21), (0.44, 0.04, 0.03), looks["chair"])


def _furnishings(stage, looks: dict) -> None:
    a.box(stage, "/World/Rug", (0.0, 0.006, 0.0), (2.0, 0.012, 1.4), looks["rug"])
    a.xform(stage, "/World/Radiator", (-HALF_X + 0.12, 0.0, 1.5))
    for i in range(16):
        a.box(stage, f"/World/Radiator/Fin{i}", (0.0, 0.45, -0.4 + 0.053 * i), (0.08, 0.6, 0.012), looks["metal"])
    a.gprim(stage, UsdGeom.Sphere, "/World/Lamp", looks["metal"], (1.5, 0.9, -1.8), radius=0.12)
    a.box(stage, "/World/Side", (1.5, 0.39, -1.8), (0.45, 0.78, 0.45), looks["shelf"])


def _sky_sun_camera(stage, directory: Path) -> None:
    a.sky_and_sun(stage, directory, SKY, SUN, SUN_IRRADIANCE, (1.0, 0.92, 0.8), 100.0)
    a.camera(stage, "/World/Camera", (1.6, 1.5, -2.1), (-0.6, 0.9, 1.0), focal=20.0)


def author_reading_room(directory: str | Path) -> Path:
    """Write the reading room into ``directory`` (scene.usda and textures/); deterministic."""
    stage = a.new_stage()
    looks = _looks(stage, Path(directory))
    _shell(stage, looks)
    _bookshelf(stage, looks)
    _chair(stage, looks)
    _furnishings(stage, looks)
    _sky_sun_camera(stage, Path(directory))
    return a.save(stage, Path(directory))
