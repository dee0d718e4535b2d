"""Geometry conversion against analytic expectations: gprims (volume, area, outward normals),
concave polygons, UVs, instancing counts and transforms."""
from __future__ import annotations

import math

import numpy as np
import pytest
from pxr import Gf, Sdf, UsdGeom

from pipeline.scenes.converted import InstancesData, MeshData, ShapeGroupData
from pipeline.scenes.framing import framing_camera, scene_bounds
from pipeline.scenes.report import conversion_report
from pipeline.scenes.usd import convert_stage
from pipeline.scenes.usd_gprim import SEGMENTS
from tests.scenes.stage_builders import add_material, add_mesh, bind, new_stage


def only_mesh(conv) -> MeshData:
    (mesh,) = [v for v in conv.scene_dict.values() if isinstance(v, MeshData)]
    return mesh


def volume_and_area(mesh: MeshData) -> tuple[float, float]:
    """Signed volume (positive for a closed outward-facing mesh) and surface area."""
    p = mesh.positions.astype(np.float64)[mesh.faces]
    cross = np.cross(p[:, 1] - p[:, 0], p[:, 2] - p[:, 0])
    return float(np.einsum("ij,ij->", p[:, 0], np.cross(p[:, 1], p[:, 2])) / 6.0), \
        float(0.5 * np.linalg.norm(cross, axis=1).sum())


def polygon_factor(n: int = SEGMENTS) -> float:
    """Area of a regular n-gon inscribed in the unit circle, over pi."""
    return n * math.sin(2 * math.pi / n) / (2 * math.pi)


@pytest.mark.parametrize("kind, attrs, volume", [
    ("Cube", {"size": 2.0}, 8.0),
    ("Sphere", {"radius": 0.5}, 4 / 3 * math.pi * 0.125),
    ("Cylinder", {"radius": 0.5, "height": 2.0, "axis": "X"}, math.pi * 0.25 * 2.0),
    ("Cone", {"radius": 0.5, "height": 1.5, "axis": "Y"}, math.pi * 0.25 * 1.5 / 3),
    ("Capsule", {"radius": 0.25, "height": 1.0, "axis": "Z"}, math.pi * 0.0625 * 1.0 + 4 / 3 * math.pi * 0.25 ** 3),
])
def test_gprims_are_closed_outward_and_sized(kind, attrs, volume):
    stage = new_stage()
    prim = stage.DefinePrim("/World/Shape", kind)
    for name, value in attrs.items():
        prim.GetAttribute(name).Set(value)
    conv = convert_stage(stage)
    assert conv.counts[kind] == 1 and conv.unsupported == {}
    mesh = only_mesh(conv)
    got, _ = volume_and_area(mesh)
    tolerance = 0.0 if kind == "Cube" else 0.04  # tessellated curves lose a little volume
    assert volume * (1 - tolerance) - 1e-9 <= got <= volume * (1 + 1e-9)
    np.testing.assert_allclose(np.linalg.norm(mesh.normals, axis=1), 1.0, atol=1e-6)
    center = mesh.positions.mean(axis=0)
    outward = np.einsum("ij,ij->i", mesh.normals, mesh.positions - center)
    assert np.mean(outward > 0) > 0.9  # normals point away from the centre
    extent = mesh.positions.max(axis=0) - mesh.positions.min(axis=0)
    if kind == "Cylinder":
        assert extent[0] == pytest.approx(2.0) and extent[1] == pytest.approx(1.0, rel=1e-3)


def test_cylinder_area_and_plane_two_sided():
    stage = new_stage()
    cyl = UsdGeom.Cylinder.Define(stage, "/World/Cyl")
    cyl.CreateRadiusAttr(1.0)
    cyl.CreateHeightAttr(1.0)
    bind(cyl, add_material(stage, "stone"))
    plane = UsdGeom.Plane.Define(stage, "/World/Plane")
    plane.CreateAxisAttr("Y")
    bind(plane, add_material(stage, "paper"))
    conv = convert_stage(stage)
    _, area = volume_and_area(conv.scene_dict["World_Cyl"])
    side = SEGMENTS * 2 * math.sin(math.pi / SEGMENTS) * 1.0  # polygon perimeter x height
    caps = 2 * math.pi * polygon_factor()
    assert area == pytest.approx(side + caps, rel=1e-6)
    quad = conv.scene_dict["World_Plane"]
    np.testing.assert_allclose(quad.normals, [[0, 1, 0]] * 4, atol=1e-7)
    assert conv.scene_dict["paper"].two_sided and not conv.scene_dict["stone"].two_sided


def test_concave_polygon_is_ear_clipped():
    stage = new_stage()
    ell = [(0, 0, 0), (2, 0, 0), (2, 1, 0), (1, 1, 0), (1, 2, 0), (0, 2, 0)]  # L shape, area 3
    add_mesh(stage, "/World/L", ell, [6], list(range(6)))
    mesh = only_mesh(convert_stage(stage))
    _, area = volume_and_area(mesh)
    assert area == pytest.approx(3.0)
    p = mesh.positions.astype(np.float64)[mesh.faces]
    normals = np.cross(p[:, 1] - p[:, 0], p[:, 2] - p[:, 0])
    assert np.all(normals[:, 2] > 0)  # no flipped (overlapping) triangles


def test_indexed_st_is_flattened_and_flipped_and_missing_st_is_box_projected():
    stage = new_stage()
    quad = add_mesh(stage, "/World/Quad", [(0, 0, 0), (2, 0, 0), (2, 2, 0), (0, 2, 0)], [4], [0, 1, 2, 3])
    st = UsdGeom.PrimvarsAPI(quad).CreatePrimvar("st", Sdf.ValueTypeNames.TexCoord2fArray,
                                                 UsdGeom.Tokens.faceVarying)
    st.Set([Gf.Vec2f(0, 0), Gf.Vec2f(1, 0.25)])
    st.SetIndices([0, 1, 1, 0])
    add_mesh(stage, "/World/Wall", [(0, 0, 5), (0, 3, 5), (0, 3, 7), (0, 0, 7)], [4], [0, 1, 2, 3])
    conv = convert_stage(stage)
    quad_mesh, wall = conv.scene_dict["World_Quad"], conv.scene_dict["World_Wall"]
    by_point = {tuple(p): tuple(uv) for p, uv in zip(quad_mesh.positions.tolist(), quad_mesh.uvs.tolist())}
    assert by_point[(0.0, 0.0, 0.0)] == (0.0, 1.0) and by_point[(2.0, 0.0, 0.0)] == (1.0, 0.75)
    # x-facing wall: UV = (z, 1 - y) in metres
    np.testing.assert_allclose(wall.uvs, np.stack([wall.positions[:, 2], 1 - wall.positions[:, 1]], 1))


def point_instancer_stage(n: int = 5):
    stage = new_stage("Z", 0.01)
    inst = UsdGeom.PointInstancer.Define(stage, "/World/Scatter")
    ball = UsdGeom.Sphere.Define(stage, "/World/Scatter/Protos/Ball")
    ball.CreateRadiusAttr(10.0)
    box = UsdGeom.Cube.Define(stage, "/World/Scatter/Protos/Box")
    box.CreateSizeAttr(20.0)
    box.AddTranslateOp().Set(Gf.Vec3d(0, 0, 10))  # prototype root transform is kept
    inst.CreatePrototypesRel().SetTargets([ball.GetPath(), box.GetPath()])
    inst.CreatePositionsAttr([Gf.Vec3f(100.0 * i, 0, 0) for i in range(n)])
    inst.CreateProtoIndicesAttr([i % 2 for i in range(n)])
    return stage


def test_point_instancer_makes_shape_groups_and_instances():
    conv = convert_stage(point_instancer_stage(5))
    groups = [v for v in conv.scene_dict.values() if isinstance(v, ShapeGroupData)]
    instances = {k: v for k, v in conv.scene_dict.items() if isinstance(v, InstancesData)}
    assert len(groups) == 2 and sum(len(v.to_worlds) for v in instances.values()) == 5
    assert conversion_report(conv)["instances"] == 5
    assert not any("PointInstancer" in w or "unsupported" in w for w in conv.warnings)
    boxes = next(v for v in instances.values() if len(v.to_worlds) == 2)
    # box instances 1 and 3 at stage x = 100 and 300 cm, lifted 10 cm (Z up -> Mitsuba Y up)
    np.testing.assert_allclose(boxes.to_worlds[:, :3, 3], [[1.0, 0.1, 0.0], [3.0, 0.1, 0.0]], atol=1e-6)
    lo, hi = scene_bounds(conv)
    np.testing.assert_allclose(lo, [-0.1, -0.1, -0.1], atol=2e-3)
    np.testing.assert_allclose(hi, [4.1, 0.2, 0.1], atol=2e-3)
    cam = framing_camera(conv)
    assert np.linalg.norm(np.subtract(cam.target, (lo + hi) / 2)) < 1e-6


def test_point_instancer_renders(scene_cache):
    import mitsuba as mi

    from pipeline.scenes.loading import with_default_sky
    from pipeline.scenes.mitsuba import build_scene

    conv = with_default_sky(convert_stage(point_instancer_stage(3)))
    scene = build_scene(conv, 16, 16, {"type": "path", "max_depth": 3})
    assert len(scene.shapes()) == 3
    img = np.array(mi.render(scene, spp=2))
    assert np.isfinite(img).all() and img.mean() > 0.05
