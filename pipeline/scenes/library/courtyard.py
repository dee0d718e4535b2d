"""Built-in ``courtyard``, authored Z-up in centimetres (metersPerUnit 0.01) to exercise the
axis and unit conversion: a 16 x 16 m paved courtyard walled on three sides and open towards
stage +Y, where the paving runs 80 m to distant buildings; an arcade of columns (a
PointInstancer), a fountain (gprims), trees (native instances of one class) at 15-60 m. Lit by
a procedural sky (DomeLight_1, EXR written next to the scene) and the sun (DistantLight):
environment lighting over a long depth range. Mitsuba world = (x, z, -y) / 100.
Slots: paving, plaster, stone, bark, foliage, building."""
from __future__ import annotations

from pathlib import Path

from pxr import Gf, Sdf, UsdGeom

from pipeline.scenes import procedural
from pipeline.scenes.library import authoring as a

HALF, WALL_HEIGHT, FAR = 800.0, 600.0, 8000.0  # cm
#: Direction towards the sun in stage coordinates (Z up), normalised.
SUN = (0.45, -0.55, 0.70)
SUN_IRRADIANCE = 3.0
SKY = dict(zenith=(0.12, 0.25, 0.6), horizon=(0.7, 0.75, 0.82), ground=(0.25, 0.23, 0.2),
           sun_elevation_deg=44.0, sun_azimuth_deg=140.0, sun_radiance=0.0)


def _looks(stage, directory: Path) -> dict:
    paving = procedural.tiles((0.5, 0.46, 0.4), (0.3, 0.28, 0.25), 0.5, 0.01, 0.12, 0.7, 0.95, seed=41)
    return {
        "paving": a.textured(stage, directory, "paving", paving, True),
        "plaster": a.material(stage, "plaster", (0.78, 0.68, 0.55), 0.9),
        "stone": a.material(stage, "stone", (0.7, 0.68, 0.64), 0.7),
        "bark": a.textured(stage, directory, "bark", procedural.wood((0.3, 0.22, 0.15), 0.5, 0.01, 0.9, 42)),
        "foliage": a.material(stage, "foliage", (0.12, 0.3, 0.08), 0.8),
        "building": a.material(stage, "building", (0.6, 0.58, 0.55), 0.9),
    }


def _ground_and_walls(stage, looks: dict) -> None:
    a.xform(stage, "/World/Ground")
    pts = [(-3000.0, -HALF, 0.0), (3000.0, -HALF, 0.0), (3000.0, FAR, 0.0), (-3000.0, FAR, 0.0)]
    a.mesh(stage, "/World/Ground/Paving", pts, [[0, 1, 2, 3]], looks["paving"],
           uvs=[(x / 100.0, y / 100.0) for x, y, _ in pts])  # st in metres
    a.xform(stage, "/World/Walls")
    t, h = 40.0, WALL_HEIGHT
    for name, center, size in [("Back", (0.0, -HALF - t / 2, h / 2), (2 * HALF + 2 * t, t, h)),
                               ("Left", (-HALF - t / 2, 0.0, h / 2), (t, 2 * HALF, h)),
                               ("Right", (HALF + t / 2, 0.0, h / 2), (t, 2 * HALF, h))]:
        a.box(stage, f"/World/Walls/{name}", center, size, looks["plaster"])
    a.box(stage, "/World/Walls/Beam", (0.0, -HALF + 150.0, 440.0), (2 * HALF, 60.0, 40.0), looks["stone"])
    a.xform(stage, "/World/Buildings")
    for i, (x, w, h) in enumerate([(-2200.0, 1600.0, 1400.0), (-300.0, 1200.0, 900.0), (1800.0, 2000.0, 1800.0)]):
        a.box(stage, f"/World/Buildings/B{i}", (x, FAR - 600.0, h / 2), (w, 800.0, h), looks["building"])


def _arcade(stage, looks: dict) -> None:
    inst = UsdGeom.PointInstancer.Define(stage, "/World/Arcade")
    proto = a.xform(stage, "/World/Arcade/Prototypes/Column")
    a.gprim(stage, UsdGeom.Cylinder, "/World/Arcade/Prototypes/Column/Shaft", looks["stone"],
            (0.0, 0.0, 205.0), radius=22.0, height=410.0, axis="Z")
    a.gprim(stage, UsdGeom.Cube, "/World/Arcade/Prototypes/Column/Capital", looks["stone"],
            (0.0, 0.0, 420.0), size=50.0)
    inst.CreatePrototypesRel().SetTargets([proto.GetPath()])
    xs = [-700.0 + 200.0 * k for k in range(8)]
    inst.CreatePositionsAttr([Gf.Vec3f(x, -HALF + 150.0, 0.0) for x in xs])
    inst.CreateProtoIndicesAttr([0] * len(xs))


def _fountain(stage, looks: dict) -> None:
    a.xform(stage, "/World/Fountain", (0.0, 100.0, 0.0))
    a.gprim(stage, UsdGeom.Cylinder_1, "/World/Fountain/Basin", looks["stone"], (0.0, 0.0, 25.0),
            radiusBottom=170.0, radiusTop=190.0, height=50.0, axis="Z")
    a.gprim(stage, UsdGeom.Capsule, "/World/Fountain/Column", looks["stone"], (0.0, 0.0, 110.0),
            radius=18.0, height=90.0, axis="Z")
    a.gprim(stage, UsdGeom.Cone, "/World/Fountain/Top", looks["stone"], (0.0, 0.0, 190.0),
            radius=35.0, height=40.0, axis="Z")


def _trees(stage, looks: dict) -> None:
    UsdGeom.Scope.Define(stage, "/World/Classes")
    a.xform(stage, "/World/Classes/Tree")
    a.gprim(stage, UsdGeom.Cylinder, "/World/Classes/Tree/Trunk", looks["bark"], (0.0, 0.0, 150.0),
            radius=14.0, height=300.0, axis="Z")
    a.gprim(stage, UsdGeom.Sphere, "/World/Classes/Tree/Crown", looks["foliage"], (0.0, 0.0, 400.0),
            radius=150.0)
    UsdGeom.Imageable(stage.GetPrimAtPath("/World/Classes")).CreateVisibilityAttr("invisible")
    a.xform(stage, "/World/Trees")
    for i, (x, y) in enumerate([(-500.0, 1500.0), (400.0, 2500.0), (-900.0, 4000.0), (700.0, 6000.0)]):
        tree = a.xform(stage, f"/World/Trees/Tree{i}", (x, y, 0.0))
        tree.GetPrim().GetReferences().AddInternalReference(Sdf.Path("/World/Classes/Tree"))
        tree.GetPrim().SetInstanceable(True)


def _sky_sun_camera(stage, directory: Path) -> None:
    a.sky_and_sun(stage, directory, SKY, SUN, SUN_IRRADIANCE, (1.0, 0.95, 0.88), 1000.0, up=(0, 0, 1))
    a.camera(stage, "/World/Camera", (-450.0, -400.0, 170.0), (200.0, 1500.0, 150.0), up=(0, 0, 1),
             focal=22.0)


def author_courtyard(directory: str | Path) -> Path:
    """Write the courtyard into ``directory`` (scene.usda and textures/); deterministic."""
    stage = a.new_stage("Z", 0.01)
    looks = _looks(stage, Path(directory))
    _ground_and_walls(stage, looks)
    _arcade(stage, looks)
    _fountain(stage, looks)
    _trees(stage, looks)
    _sky_sun_camera(stage, Path(directory))
    return a.save(stage, Path(directory))
