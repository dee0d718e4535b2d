"""Built-in ``living_room``: a closed 5 x 3 x 5 m room (Y up, metres; x and z in [-2.5, 2.5],
floor y = 0) with a sofa against the back wall (z = -2.5), a coffee table with a metal sphere,
an octagonal pouf (n-gon caps, indexed faceVarying normals), one RectLight on the ceiling and
a camera. Material slots: floor, walls, ceiling, sofa, table, metal_object, pouf."""
from __future__ import annotations

import math
from pathlib import Path

from pxr import Gf, Sdf, Usd, UsdGeom, UsdLux, UsdShade

HALF_WIDTH, HEIGHT = 2.5, 3.0

#: slot -> (diffuseColor, metallic, roughness)
MATERIALS: dict[str, tuple[tuple[float, float, float], float, float]] = {
    "floor": ((0.45, 0.30, 0.18), 0.0, 0.6),
    "walls": ((0.75, 0.73, 0.68), 0.0, 0.9),
    "ceiling": ((0.80, 0.80, 0.80), 0.0, 0.95),
    "sofa": ((0.22, 0.32, 0.55), 0.0, 0.8),
    "table": ((0.50, 0.34, 0.20), 0.0, 0.4),
    "metal_object": ((0.90, 0.75, 0.45), 1.0, 0.25),
    "pouf": ((0.60, 0.20, 0.18), 0.0, 0.9),
}
#: Ceiling light: size (m), radiance (color * intensity, unnormalized).
LIGHT_SIZE, LIGHT_COLOR, LIGHT_INTENSITY = (1.2, 0.8), (1.0, 0.95, 0.85), 16.0

# Unit-cube corners and its six faces, counter-clockwise seen from outside, with their normals.
_CORNERS = [(-1, -1, -1), (1, -1, -1), (1, 1, -1), (-1, 1, -1),
            (-1, -1, 1), (1, -1, 1), (1, 1, 1), (-1, 1, 1)]
_FACES = {"-z": ([0, 3, 2, 1], (0, 0, -1)), "+z": ([4, 5, 6, 7], (0, 0, 1)),
          "-x": ([0, 4, 7, 3], (-1, 0, 0)), "+x": ([1, 2, 6, 5], (1, 0, 0)),
          "-y": ([0, 1, 5, 4], (0, -1, 0)), "+y": ([3, 7, 6, 2], (0, 1, 0))}


def _materials(stage: Usd.Stage) -> dict[str, UsdShade.Material]:
    UsdGeom.Scope.Define(stage, "/World/Looks")
    out = {}
    for slot, (color, metallic, roughness) in MATERIALS.items():
        material = UsdShade.Material.Define(stage, f"/World/Looks/{slot}")
        shader = UsdShade.Shader.Define(stage, f"/World/Looks/{slot}/PreviewSurface")
        shader.CreateIdAttr("UsdPreviewSurface")
        shader.CreateInput("diffuseColor", Sdf.ValueTypeNames.Color3f).Set(Gf.Vec3f(*color))
        shader.CreateInput("metallic", Sdf.ValueTypeNames.Float).Set(metallic)
        shader.CreateInput("roughness", Sdf.ValueTypeNames.Float).Set(roughness)
        material.CreateSurfaceOutput().ConnectToSource(shader.ConnectableAPI(), "surface")
        out[slot] = material
    return out


def _mesh(stage: Usd.Stage, path: str, points, faces: list[list[int]],
          material: UsdShade.Material) -> UsdGeom.Mesh:
    mesh = UsdGeom.Mesh.Define(stage, path)
    mesh.CreatePointsAttr([Gf.Vec3f(*p) for p in points])
    mesh.CreateFaceVertexCountsAttr([len(f) for f in faces])
    mesh.CreateFaceVertexIndicesAttr([i for f in faces for i in f])
    mesh.CreateSubdivisionSchemeAttr(UsdGeom.Tokens.none)
    UsdShade.MaterialBindingAPI.Apply(mesh.GetPrim()).Bind(material)
    return mesh


def _box(stage: Usd.Stage, path: str, center, size, material: UsdShade.Material,
         uniform_normals: bool = True) -> None:
    """Axis-aligned box (metres) with outward faces, optionally with uniform normals."""
    points = [tuple(c + s / 2 * k for c, s, k in zip(center, size, corner)) for corner in _CORNERS]
    mesh = _mesh(stage, path, points, [f for f, _ in _FACES.values()], material)
    if uniform_normals:
        mesh.CreateNormalsAttr([Gf.Vec3f(*n) for _, n in _FACES.values()])
        mesh.SetNormalsInterpolation(UsdGeom.Tokens.uniform)


def _room(stage: Usd.Stage, looks: dict[str, UsdShade.Material]) -> None:
    """Floor, ceiling and walls: the faces of the room box, wound to face inwards."""
    size = (2 * HALF_WIDTH, HEIGHT, 2 * HALF_WIDTH)
    points = [tuple(s / 2 * k + (HEIGHT / 2 if axis == 1 else 0.0)
                    for axis, (s, k) in enumerate(zip(size, corner))) for corner in _CORNERS]
    inward = {name: face[::-1] for name, (face, _) in _FACES.items()}
    _mesh(stage, "/World/Room/Floor", points, [inward["-y"]], looks["floor"])
    _mesh(stage, "/World/Room/Ceiling", points, [inward["+y"]], looks["ceiling"])
    _mesh(stage, "/World/Room/Walls", points, [inward[k] for k in ("-x", "+x", "-z", "+z")],
          looks["walls"])


def _sphere(stage: Usd.Stage, path: str, radius: float, material: UsdShade.Material,
            n_lon: int = 24, n_lat: int = 12) -> None:
    """UV sphere around the local origin: quads and pole triangles, vertex normals."""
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
    mesh = _mesh(stage, path, [tuple(radius * c for c in n) for n in normals], faces, material)
    mesh.CreateNormalsAttr([Gf.Vec3f(*n) for n in normals])
    mesh.SetNormalsInterpolation(UsdGeom.Tokens.vertex)


def _prism(stage: Usd.Stage, path: str, radius: float, height: float, sides: int,
           material: UsdShade.Material) -> None:
    """Prism on y = 0 with n-gon caps and flat, indexed faceVarying normals."""
    angles = [2 * math.pi * k / sides for k in range(sides)]
    points = [(radius * math.cos(a), y, radius * math.sin(a)) for y in (0.0, height) for a in angles]
    bottom, top = list(range(sides)), [sides + k for k in reversed(range(sides))]
    walls = [[k, sides + k, sides + (k + 1) % sides, (k + 1) % sides] for k in range(sides)]
    mesh = _mesh(stage, path, points, [bottom, top] + walls, material)
    mid = [a + math.pi / sides for a in angles]
    normals = [(0.0, -1.0, 0.0), (0.0, 1.0, 0.0)] + [(math.cos(a), 0.0, math.sin(a)) for a in mid]
    primvar = UsdGeom.PrimvarsAPI(mesh).CreatePrimvar(
        "normals", Sdf.ValueTypeNames.Normal3fArray, UsdGeom.Tokens.faceVarying)
    primvar.Set([Gf.Vec3f(*n) for n in normals])
    primvar.SetIndices([0] * sides + [1] * sides + [2 + k for k in range(sides) for _ in range(4)])


def _xform(stage: Usd.Stage, path: str, translate, rotate_y: float = 0.0) -> None:
    xf = UsdGeom.Xform.Define(stage, path)
    xf.AddTranslateOp().Set(Gf.Vec3d(*translate))
    if rotate_y:
        xf.AddRotateYOp().Set(rotate_y)


def _furniture(stage: Usd.Stage, looks: dict[str, UsdShade.Material]) -> None:
    _xform(stage, "/World/Sofa", (0.0, 0.0, -2.0))
    for name, center, size in [("Seat", (0, 0.22, 0.05), (2.0, 0.44, 0.8)),
                               ("Back", (0, 0.5, -0.3), (2.0, 1.0, 0.25)),
                               ("ArmLeft", (-1.1, 0.33, 0.0), (0.25, 0.66, 0.9)),
                               ("ArmRight", (1.1, 0.33, 0.0), (0.25, 0.66, 0.9))]:
        _box(stage, f"/World/Sofa/{name}", center, size, looks["sofa"])
    _xform(stage, "/World/Table", (0.0, 0.0, -0.8), rotate_y=10.0)
    _box(stage, "/World/Table/Top", (0, 0.42, 0), (1.2, 0.06, 0.6), looks["table"],
         uniform_normals=False)
    for i, (x, z) in enumerate([(-0.55, -0.25), (0.55, -0.25), (-0.55, 0.25), (0.55, 0.25)]):
        _box(stage, f"/World/Table/Leg{i}", (x, 0.195, z), (0.05, 0.39, 0.05), looks["table"],
             uniform_normals=False)
    _xform(stage, "/World/Table/Ornament", (0.25, 0.6, 0.0))
    _sphere(stage, "/World/Table/Ornament/Sphere", 0.15, looks["metal_object"])
    _xform(stage, "/World/Pouf", (1.6, 0.0, -0.6), rotate_y=15.0)
    _prism(stage, "/World/Pouf/Body", 0.3, 0.4, 8, looks["pouf"])


def _light_and_camera(stage: Usd.Stage) -> None:
    light = UsdLux.RectLight.Define(stage, "/World/CeilingLight")
    light.AddTranslateOp().Set(Gf.Vec3d(0.0, HEIGHT - 0.02, -0.5))
    light.AddRotateXOp().Set(-90.0)  # the light's -Z (its emission axis) points down
    light.CreateWidthAttr(LIGHT_SIZE[0])
    light.CreateHeightAttr(LIGHT_SIZE[1])
    light.CreateColorAttr(Gf.Vec3f(*LIGHT_COLOR))
    light.CreateIntensityAttr(LIGHT_INTENSITY)
    camera = UsdGeom.Camera.Define(stage, "/World/Camera")
    eye, target = Gf.Vec3d(1.6, 1.6, 2.2), Gf.Vec3d(-0.3, 0.6, -1.2)
    view = Gf.Matrix4d().SetLookAt(eye, target, Gf.Vec3d(0, 1, 0))
    camera.AddTransformOp().Set(view.GetInverse())
    camera.CreateFocalLengthAttr(24.0)
    camera.CreateHorizontalApertureAttr(36.0)
    camera.CreateVerticalApertureAttr(24.0)


def author_living_room(path: str | Path) -> Path:
    """Write the living room as a .usda file at ``path`` (deterministic content)."""
    stage = Usd.Stage.CreateInMemory()
    UsdGeom.SetStageUpAxis(stage, UsdGeom.Tokens.y)
    UsdGeom.SetStageMetersPerUnit(stage, 1.0)
    stage.SetDefaultPrim(UsdGeom.Xform.Define(stage, "/World").GetPrim())
    looks = _materials(stage)
    UsdGeom.Xform.Define(stage, "/World/Room")
    _room(stage, looks)
    _furniture(stage, looks)
    _light_and_camera(stage)
    stage.GetRootLayer().Export(str(path))
    return Path(path)
