"""USD -> Mitsuba conversion against analytic expectations on small authored stages."""
from __future__ import annotations

import math

import mitsuba as mi
import numpy as np
import pytest
from pxr import Gf, Sdf, UsdGeom, UsdLux, UsdShade

from pipeline.scenes.converted import MeshData
from pipeline.scenes.mitsuba import build_scene
from pipeline.scenes.usd import convert_stage
from tests.scenes.stage_builders import add_material, add_mesh, bind, look_at_camera, new_stage, unit_quad

PATH = {"type": "path", "max_depth": 3}


def meshes(conv) -> dict[str, MeshData]:
    return {k: v for k, v in conv.scene_dict.items() if isinstance(v, MeshData)}


def face_normals(mesh: MeshData) -> np.ndarray:
    p = mesh.positions.astype(np.float64)[mesh.faces]
    n = np.cross(p[:, 1] - p[:, 0], p[:, 2] - p[:, 0])
    return n / np.linalg.norm(n, axis=1, keepdims=True)


@pytest.mark.parametrize("up_axis", ["Y", "Z"])
def test_camera_direction_and_fov(up_axis):
    stage = new_stage(up_axis)
    eye, target = np.array([1.0, 2.0, 3.0]), np.array([-0.5, 0.2, -1.0])
    up = (0, 1, 0) if up_axis == "Y" else (0, 0, 1)
    look_at_camera(stage, "/World/Camera", eye, target, focal=30.0, h_aperture=36.0,
                   v_aperture=20.25, up=up)
    conv = convert_stage(stage)
    to_y_up = np.eye(3) if up_axis == "Y" else np.array([[1, 0, 0], [0, 0, 1], [0, -1, 0]])
    expected_dir = to_y_up @ (target - eye) / np.linalg.norm(target - eye)
    cam = conv.camera
    direction = np.subtract(cam.target, cam.origin)
    np.testing.assert_allclose(direction / np.linalg.norm(direction), expected_dir, atol=1e-6)
    np.testing.assert_allclose(cam.origin, to_y_up @ eye, atol=1e-6)
    np.testing.assert_allclose(cam.up @ expected_dir, 0.0, atol=1e-6)
    assert cam.fov_deg == pytest.approx(math.degrees(2 * math.atan(36.0 / 2 / 30.0)), abs=1e-5)
    assert cam.aspect == pytest.approx(36.0 / 20.25)

    params = mi.traverse(build_scene(conv, 8, 8, PATH))
    matrix = np.array(params["sensor.to_world"].matrix).reshape(4, 4)
    np.testing.assert_allclose(matrix[:3, 2], expected_dir, atol=1e-6)  # Mitsuba looks down +Z
    assert params["sensor.x_fov"][0] == pytest.approx(cam.fov_deg, abs=1e-5)


def test_image_right_is_camera_right():
    """A lit quad to the camera's right lands in the right half of the image."""
    stage = new_stage()
    look_at_camera(stage, "/World/Camera", (0, 0, 5), (0, 0, 0), v_aperture=36.0)
    quad = unit_quad(stage, "/World/Quad")
    UsdGeom.XformCommonAPI(quad).SetTranslate(Gf.Vec3d(1.2, 0, 0))
    UsdGeom.XformCommonAPI(quad).SetScale(Gf.Vec3f(0.5, 0.5, 1))
    light = UsdLux.SphereLight.Define(stage, "/World/Light")
    light.AddTranslateOp().Set(Gf.Vec3d(1.2, 0, 1.0))
    light.CreateRadiusAttr(0.05)
    light.CreateIntensityAttr(200.0)
    img = np.array(mi.render(build_scene(convert_stage(stage), 16, 16, PATH), spp=4, seed=0))
    assert img[:, 8:].mean() > 1e-3 and img[:, :8].max() == 0.0


def test_rect_light_normal_and_radiance():
    stage = new_stage()
    light = UsdLux.RectLight.Define(stage, "/World/Light")
    light.AddTranslateOp().Set(Gf.Vec3d(0.0, 2.0, 0.0))
    light.AddRotateXOp().Set(-90.0)
    light.CreateWidthAttr(2.0)
    light.CreateHeightAttr(0.5)
    light.CreateIntensityAttr(3.0)
    light.CreateExposureAttr(1.0)
    light.CreateColorAttr(Gf.Vec3f(1.0, 0.5, 0.25))
    normalized = UsdLux.RectLight.Define(stage, "/World/Normalized")
    normalized.AddScaleOp().Set(Gf.Vec3f(2.0, 2.0, 2.0))
    normalized.CreateWidthAttr(2.0)
    normalized.CreateHeightAttr(1.5)
    normalized.CreateNormalizeAttr(True)
    conv = convert_stage(stage)
    assert conv.warnings == []
    rect = conv.scene_dict["World_Light"]
    np.testing.assert_allclose(rect["emitter"]["radiance"]["value"], [6.0, 3.0, 1.5])
    area = conv.scene_dict["World_Normalized"]["emitter"]["radiance"]["value"]
    np.testing.assert_allclose(area, [1 / 12.0] * 3)  # 2 x 1.5 m scaled by 2 -> 12 m^2

    scene = build_scene(conv, 8, 8, PATH)
    shapes = {s.id(): s for s in scene.shapes()}
    ps = shapes["World_Light"].sample_position(0.0, mi.Point2f(0.5, 0.5))
    np.testing.assert_allclose(np.array(ps.n).ravel(), [0, -1, 0], atol=1e-6)
    np.testing.assert_allclose(np.array(ps.p).ravel(), [0, 2, 0], atol=1e-6)
    assert shapes["World_Light"].surface_area()[0] == pytest.approx(1.0, rel=1e-6)


def test_sphere_light_and_point():
    stage = new_stage()
    sphere = UsdLux.SphereLight.Define(stage, "/World/Bulb")
    sphere.AddTranslateOp().Set(Gf.Vec3d(1, 2, 3))
    sphere.CreateRadiusAttr(0.5)
    sphere.CreateIntensityAttr(2.0)
    point = UsdLux.SphereLight.Define(stage, "/World/Point")
    point.CreateRadiusAttr(0.5)
    point.CreateIntensityAttr(2.0)
    point.CreateTreatAsPointAttr(True)
    d = convert_stage(stage).scene_dict
    assert d["World_Bulb"]["center"] == pytest.approx([1, 2, 3])
    assert d["World_Bulb"]["radius"] == pytest.approx(0.5)
    np.testing.assert_allclose(d["World_Bulb"]["emitter"]["radiance"]["value"], [2.0] * 3)
    np.testing.assert_allclose(d["World_Point"]["intensity"]["value"], [2.0 * math.pi * 0.25] * 3)


def test_z_up_normals_and_meters_per_unit():
    stage = new_stage("Z", meters_per_unit=0.01)
    quad = unit_quad(stage, "/World/Ground", z=100.0)
    quad.CreateNormalsAttr([Gf.Vec3f(0, 0, 1)] * 4)
    quad.SetNormalsInterpolation("vertex")
    conv = convert_stage(stage)
    assert (conv.up_axis, conv.meters_per_unit) == ("Z", 0.01)
    mesh = meshes(conv)["World_Ground"]
    np.testing.assert_allclose(mesh.normals, [[0, 1, 0]] * 4, atol=1e-7)
    np.testing.assert_allclose(mesh.positions[0], [-0.01, 1.0, 0.01], atol=1e-7)
    np.testing.assert_allclose(face_normals(mesh), [[0, 1, 0]] * 2, atol=1e-6)


def test_ngon_triangulation_and_holes():
    stage = new_stage()
    pentagon = [(math.cos(a), math.sin(a), 0) for a in np.linspace(0, 2 * math.pi, 6)[:-1]]
    hexagon = [(3 + math.cos(a), math.sin(a), 0) for a in np.linspace(0, 2 * math.pi, 7)[:-1]]
    square = [(6, 0, 0), (7, 0, 0), (7, 1, 0), (6, 1, 0)]
    tri = [(9, 0, 0), (10, 0, 0), (9, 1, 0)]
    points = pentagon + hexagon + square + tri
    counts = [5, 6, 4, 3, 2]
    indices = list(range(18)) + [0, 1]
    add_mesh(stage, "/World/Poly", points, counts, indices, holeIndices=[3])
    conv = convert_stage(stage)
    mesh = meshes(conv)["World_Poly"]
    assert len(mesh.faces) == 3 + 4 + 2  # the triangle is a hole, the 2-gon is dropped
    assert any("fewer than 3 vertices" in w for w in conv.warnings)
    p = mesh.positions.astype(np.float64)[mesh.faces]
    area = 0.5 * np.linalg.norm(np.cross(p[:, 1] - p[:, 0], p[:, 2] - p[:, 0]), axis=1).sum()
    expected = 2.5 * math.sin(2 * math.pi / 5) + 3 * math.sin(2 * math.pi / 6) + 1.0
    assert area == pytest.approx(expected, rel=1e-6)
    np.testing.assert_allclose(face_normals(mesh), [[0, 0, 1]] * 9, atol=1e-6)


@pytest.mark.parametrize("orientation, mirror, expected_z", [
    ("rightHanded", False, 1.0), ("leftHanded", False, -1.0),
    ("rightHanded", True, 1.0), ("leftHanded", True, -1.0)])
def test_winding(orientation, mirror, expected_z):
    stage = new_stage()
    parent = UsdGeom.Xform.Define(stage, "/World/Parent")
    if mirror:
        parent.AddScaleOp().Set(Gf.Vec3f(-1, 1, 1))
    add_mesh(stage, "/World/Parent/Tri", [(0, 0, 0), (1, 0, 0), (0, 1, 0)], [3], [0, 1, 2],
             orientation=orientation)
    mesh = meshes(convert_stage(stage))["World_Parent_Tri"]
    np.testing.assert_allclose(face_normals(mesh)[0], [0, 0, expected_z], atol=1e-7)


def test_normal_interpolations_and_indexed_primvars():
    stage = new_stage()
    points = [(0, 0, 0), (1, 0, 0), (1, 1, 0), (0, 1, 0), (2, 0, 0), (2, 1, 0)]
    uniform = add_mesh(stage, "/World/Uniform", points, [4, 4], [0, 1, 2, 3, 1, 4, 5, 2])
    uniform.CreateNormalsAttr([Gf.Vec3f(0, 0, 1), Gf.Vec3f(0, 1, 0)])
    uniform.SetNormalsInterpolation("uniform")
    indexed = add_mesh(stage, "/World/Indexed", points, [4, 4], [0, 1, 2, 3, 1, 4, 5, 2])
    primvar = UsdGeom.PrimvarsAPI(indexed).CreatePrimvar(
        "normals", Sdf.ValueTypeNames.Normal3fArray, UsdGeom.Tokens.faceVarying)
    primvar.Set([Gf.Vec3f(0, 0, 2), Gf.Vec3f(1, 0, 0)])  # unnormalized on purpose
    primvar.SetIndices([0, 0, 0, 0, 1, 1, 1, 1])
    parts = meshes(convert_stage(stage))
    faces = ([0, 1, 2, 3], [1, 4, 5, 2])
    for name, second in (("World_Uniform", (0, 1, 0)), ("World_Indexed", (1, 0, 0))):
        mesh = parts[name]
        assert len(mesh.positions) == 8  # unwelded: one vertex per face corner
        got = {(tuple(p), tuple(np.round(n, 6))) for p, n in zip(mesh.positions.tolist(), mesh.normals)}
        expected = {(tuple(map(float, points[i])), normal) for face, normal in zip(faces, ((0, 0, 1), second))
                    for i in face}
        assert got == expected


def test_xform_hierarchy_and_untyped_parent():
    stage = new_stage()
    outer = UsdGeom.Xform.Define(stage, "/World/Outer")
    outer.AddTranslateOp().Set(Gf.Vec3d(1, 0, 0))
    inner = UsdGeom.Xform.Define(stage, "/World/Outer/Inner")
    inner.AddRotateZOp().Set(90.0)
    add_mesh(stage, "/World/Outer/Inner/Tri", [(1, 0, 0), (0, 1, 0), (0, 0, 1)], [3], [0, 1, 2])
    untyped = stage.DefinePrim("/World/Untyped")
    UsdGeom.Xformable(untyped).AddTranslateOp().Set(Gf.Vec3d(0, 5, 0))
    conv = convert_stage(stage)
    np.testing.assert_allclose(meshes(conv)["World_Outer_Inner_Tri"].positions,
                               [[1, 1, 0], [0, 0, 0], [1, 0, 1]], atol=1e-6)
    assert any("untyped prim /World/Untyped" in w for w in conv.warnings)


def test_materials_subsets_and_warnings():
    stage = new_stage()
    wood = add_material(stage, "wood", color=(0.4, 0.3, 0.2), metallic=0.0, roughness=0.7)
    steel = add_material(stage, "steel", color=(0.8, 0.8, 0.8), metallic=1.0, roughness=0.2)
    textured = add_material(stage, "textured")
    texture = UsdShade.Shader.Define(stage, "/World/Looks/textured/Tex")
    texture.CreateIdAttr("UsdUVTexture")
    surface = UsdShade.Shader(stage.GetPrimAtPath("/World/Looks/textured/Surface"))
    surface.GetInput("diffuseColor").ConnectToSource(
        texture.CreateOutput("rgb", Sdf.ValueTypeNames.Float3))
    mesh = add_mesh(stage, "/World/Two", [(0, 0, 0), (1, 0, 0), (1, 1, 0), (0, 1, 0), (2, 0, 0),
                                          (2, 1, 0)], [4, 4], [0, 1, 2, 3, 1, 4, 5, 2])
    bind(mesh, wood)
    subset = UsdShade.MaterialBindingAPI(mesh).CreateMaterialBindSubset("right", [1])
    bind(subset, steel)
    bind(unit_quad(stage, "/World/Textured"), textured)
    unit_quad(stage, "/World/Bare")
    stage.DefinePrim("/World/Hair", "BasisCurves")
    hidden = unit_quad(stage, "/World/Hidden")
    hidden.CreateVisibilityAttr("invisible")
    conv = convert_stage(stage)

    assert conv.slots == ["wood", "steel", "textured", "unbound"]
    steel_slot = conv.scene_dict["steel"]
    assert (steel_slot.metallic, steel_slot.base_color) == (1.0, pytest.approx((0.8, 0.8, 0.8)))
    assert steel_slot.roughness == pytest.approx(0.2)
    parts = meshes(conv)
    assert {k: v.slot for k, v in parts.items()} == {
        "World_Two__wood": "wood", "World_Two__steel": "steel",
        "World_Textured": "textured", "World_Bare": "unbound"}
    assert len(parts["World_Two__steel"].faces) == 2
    text = "\n".join(conv.warnings)
    assert "texture /World/Looks/textured/Tex has no file; fallback used" in text
    assert "unsupported prim type 'BasisCurves' at /World/Hair" in text
    assert conv.unsupported == {"/World/Hair": "BasisCurves"}
    assert "without a bound material or displayColor (first: /World/Bare)" in text
    assert "Hidden" not in text
