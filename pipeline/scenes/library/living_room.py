"""Built-in ``living_room``: a closed 5 x 3 x 5 m room (Y up, metres; x and z in [-2.5, 2.5],
floor y = 0) with a parquet floor, a fabric sofa against the back wall (z = -2.5), a wooden
coffee table with a metal sphere, an octagonal fabric pouf (n-gon caps, indexed faceVarying
normals), one RectLight on the ceiling and a camera. Diffuse interreflection under one area
light. Material slots: floor, walls, ceiling, sofa, table, metal_object, pouf."""
from __future__ import annotations

import math
from pathlib import Path

from pxr import Gf, Sdf, UsdGeom, UsdLux

from pipeline.scenes import procedural
from pipeline.scenes.library import authoring as a

HALF_WIDTH, HEIGHT = 2.5, 3.0
#: Ceiling light: size (m), radiance (color * intensity, unnormalized).
LIGHT_SIZE, LIGHT_COLOR, LIGHT_INTENSITY = (1.2, 0.8), (1.0, 0.95, 0.85), 16.0


def _looks(stage, directory: Path) -> dict:
    return {
        "floor": a.textured(stage, directory, "floor",
                          procedural.parquet((0.45, 0.30, 0.18), 0.12, 0.8, 0.15, 0.5, seed=11), True),
        "walls": a.material(stage, "walls", (0.75, 0.73, 0.68), 0.9),
        "ceiling": a.material(stage, "ceiling", (0.80, 0.80, 0.80), 0.95),
        "sofa": a.textured(stage, directory, "sofa", procedural.fabric((0.22, 0.32, 0.55), 0.01, 0.3, 0.9, 12)),
        "table": a.textured(stage, directory, "table", procedural.wood((0.50, 0.34, 0.20), 0.6, 0.05, 0.4, 14)),
        "metal_object": a.material(stage, "metal_object", (0.90, 0.75, 0.45), 0.25, metallic=1.0),
        "pouf": a.textured(stage, directory, "pouf", procedural.fabric((0.60, 0.20, 0.18), 0.008, 0.25, 0.9, 13)),
    }


def _room(stage, looks: dict) -> None:
    """Floor (UVs in metres over its 5 m tile: one parquet tile), ceiling and walls, inwards."""
    a.xform(stage, "/World/Room")
    w = HALF_WIDTH
    a.mesh(stage, "/World/Room/Floor", [(-w, 0, -w), (-w, 0, w), (w, 0, w), (w, 0, -w)], [[0, 1, 2, 3]],
           looks["floor"], uvs=[(0, 0), (0, 2 * w), (2 * w, 2 * w), (2 * w, 0)])
    a.box(stage, "/World/Room/Ceiling", (0, HEIGHT / 2, 0), (2 * w, HEIGHT, 2 * w), looks["ceiling"],
          inward=True, faces=("+y",))
    a.box(stage, "/World/Room/Walls", (0, HEIGHT / 2, 0), (2 * w, HEIGHT, 2 * w), looks["walls"],
          inward=True, faces=("-x", "+x", "-z", "+z"))


def _sphere(stage, path: str, radius: float, mat, n_lon: int = 24, n_lat: int = 12) -> None:
    """UV sphere mesh around the local origin: quads and pole triangles, vertex normals."""
    normals = [(0.0, 1.0, 0.0)]
    for i in range(1, n_lat):
        theta = math.pi * i / n_lat
        normals += [(math.sin(theta) * math.cos(2 * math.pi * j / n_lon), math.cos(theta),
                     math.sin(theta) * math.sin(2 * math.pi * j / n_lon)) for j in range(n_lon)]
    normals.append((0.0, -1.0, 0.0))

    def ring(i: int, j: int) -> int:
        return 1 + (i - 1) * n_lon + j % n_lon

    south = len(normals) - 1
    faces = [[0, ring(1, j + 1), ring(1, j)] for j in range(n_lon)]
    faces += [[ring(i, j), ring(i, j + 1), ring(i + 1, j + 1), ring(i + 1, j)]
              for i in range(1, n_lat - 1) for j in range(n_lon)]
    faces += [[ring(n_lat - 1, j), ring(n_lat - 1, j + 1), south] for j in range(n_lon)]
    mesh = a.mesh(stage, path, [tuple(radius * c for c in n) for n in normals], faces, mat)
    mesh.CreateNormalsAttr([Gf.Vec3f(*n) for n in normals])
    mesh.SetNormalsInterpolation(UsdGeom.Tokens.vertex)


def _prism(stage, path: str, radius: float, height: float, sides: int, mat) -> None:
    """Prism on y = 0 with n-gon caps and flat, indexed faceVarying normals."""
    angles = [2 * math.pi * k / sides for k in range(sides)]
    points = [(radius * math.cos(t), y, radius * math.sin(t)) for y in (0.0, height) for t in angles]
    bottom, top = list(range(sides)), [sides + k for k in reversed(range(sides))]
    walls = [[k, sides + k, sides + (k + 1) % sides, (k + 1) % sides] for k in range(sides)]
    mesh = a.mesh(stage, path, points, [bottom, top] + walls, mat)
    mid = [t + math.pi / sides for t in angles]
    normals = [(0.0, -1.0, 0.0), (0.0, 1.0, 0.0)] + [(math.cos(t), 0.0, math.sin(t)) for t in mid]
    primvar = UsdGeom.PrimvarsAPI(mesh).CreatePrimvar(
        "normals", Sdf.ValueTypeNames.Normal3fArray, UsdGeom.Tokens.faceVarying)
    primvar.Set([Gf.Vec3f(*n) for n in normals])
    primvar.SetIndices([0] * sides + [1] * sides + [2 + k for k in range(sides) for _ in range(4)])


def _furniture(stage, looks: dict) -> None:
    a.xform(stage, "/World/Sofa", (0.0, 0.0, -2.0))
    for name, center, size in [("Seat", (0, 0.22, 0.05), (2.0, 0.44, 0.8)),
                               ("Back", (0, 0.5, -0.3), (2.0, 1.0, 0.25)),
                               ("ArmLeft", (-1.1, 0.33, 0.0), (0.25, 0.66, 0.9)),
                               ("ArmRight", (1.1, 0.33, 0.0), (0.25, 0.66, 0.9))]:
        a.box(stage, f"/World/Sofa/{name}", center, size, looks["sofa"])
    a.xform(stage, "/World/Table", (0.0, 0.0, -0.8), rotate_y=10.0)
    a.box(stage, "/World/Table/Top", (0, 0.42, 0), (1.2, 0.06, 0.6), looks["table"])
    for i, (x, z) in enumerate([(-0.55, -0.25), (0.55, -0.25), (-0.55, 0.25), (0.55, 0.25)]):
        a.box(stage, f"/World/Table/Leg{i}", (x, 0.195, z), (0.05, 0.39, 0.05), looks["table"])
    a.xform(stage, "/World/Table/Ornament", (0.25, 0.6, 0.0))
    _sphere(stage, "/World/Table/Ornament/Sphere", 0.15, looks["metal_object"])
    a.xform(stage, "/World/Pouf", (1.6, 0.0, -0.6), rotate_y=15.0)
    _prism(stage, "/World/Pouf/Body", 0.3, 0.4, 8, looks["pouf"])


def _light_and_camera(stage) -> None:
    light = UsdLux.RectLight.Define(stage, "/World/CeilingLight")
    light.AddTranslateOp().Set(Gf.Vec3d(0.0, HEIGHT - 0.02, -0.5))
    light.AddRotateXOp().Set(-90.0)  # the light's -Z (its emission axis) points down
    light.CreateWidthAttr(LIGHT_SIZE[0])
    light.CreateHeightAttr(LIGHT_SIZE[1])
    light.CreateColorAttr(Gf.Vec3f(*LIGHT_COLOR))
    light.CreateIntensityAttr(LIGHT_INTENSITY)
    a.camera(stage, "/World/Camera", (1.6, 1.6, 2.2), (-0.3, 0.6, -1.2))


def author_living_room(directory: str | Path) -> Path:
    """Write the living room into ``directory`` (scene.usda and textures/); deterministic."""
    stage = a.new_stage()
    looks = _looks(stage, Path(directory))
    _room(stage, looks)
    _furniture(stage, looks)
    _light_and_camera(stage)
    return a.save(stage, Path(directory))
