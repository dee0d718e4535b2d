"""Composed stages: sublayers, references, payloads, variants chosen in the spec, time codes,
named cameras, purposes, visibility, native instancing and subdivision."""
from __future__ import annotations

import numpy as np
import pytest
from pxr import Gf, UsdGeom, UsdShade

from pipeline.scenes import SceneError, load_scene
from pipeline.scenes.converted import MeshData
from pipeline.scenes.usd import convert_stage
from schemas.spec import StageOptions
from tests.scenes.stage_builders import add_material, add_mesh, bind, look_at_camera, new_stage, unit_quad


def meshes(conv) -> dict[str, MeshData]:
    return {k: v for k, v in conv.scene_dict.items() if isinstance(v, MeshData)}


@pytest.fixture
def composed(tmp_path):
    """scene.usda: a sublayer with a quad, a reference and a payload to other files, and a prim
    with a 'look' variant set (red / blue materials)."""
    for name, z in (("sub", 0.0), ("ref", 1.0), ("pay", 2.0)):
        layer = new_stage(path=str(tmp_path / f"{name}.usda"))
        unit_quad(layer, f"/World/{name.capitalize()}Quad", z=z)
        layer.SetDefaultPrim(layer.GetPrimAtPath("/World"))
        layer.Save()
    stage = new_stage(path=str(tmp_path / "scene.usda"))
    stage.GetRootLayer().subLayerPaths.append("./sub.usda")
    stage.DefinePrim("/World/Referenced").GetReferences().AddReference("./ref.usda")
    stage.DefinePrim("/World/Loaded").GetPayloads().AddPayload("./pay.usda")
    red, blue = add_material(stage, "red", (0.9, 0.1, 0.1)), add_material(stage, "blue", (0.1, 0.1, 0.9))
    chair = UsdGeom.Xform.Define(stage, "/World/Chair")
    sets = chair.GetPrim().GetVariantSets().AddVariantSet("look")
    for name, material in (("red", red), ("blue", blue)):
        sets.AddVariant(name)
        sets.SetVariantSelection(name)
        with sets.GetVariantEditContext():
            bind(unit_quad(stage, "/World/Chair/Seat", z=3.0), material)
    sets.SetVariantSelection("red")
    stage.Save()
    return tmp_path


def test_sublayers_references_payloads_and_default_variant(composed):
    conv = load_scene(str(composed / "scene.usda"))
    assert {"World_SubQuad", "World_Referenced_RefQuad", "World_Loaded_PayQuad",
            "World_Chair_Seat"} <= set(meshes(conv))
    assert meshes(conv)["World_Chair_Seat"].slot == "red"


def test_variant_chosen_in_the_spec(composed):
    before = (composed / "scene.usda").read_bytes()
    options = StageOptions(variants={"/World/Chair": {"look": "blue"}})
    conv = load_scene(str(composed / "scene.usda"), options=options)
    assert meshes(conv)["World_Chair_Seat"].slot == "blue"
    assert (composed / "scene.usda").read_bytes() == before  # selected in the session layer only


@pytest.mark.parametrize("variants, message", [
    ({"/World/Nope": {"look": "blue"}}, r"stage\.variants\./World/Nope: no such prim"),
    ({"/World/Chair": {"colour": "blue"}}, r"stage\.variants\./World/Chair\.colour: no such variant set"),
    ({"/World/Chair": {"look": "green"}}, r"stage\.variants\./World/Chair\.look: no variant 'green'.*'blue'"),
])
def test_bad_variant_selection_names_the_field(composed, variants, message):
    with pytest.raises(SceneError, match=message):
        load_scene(str(composed / "scene.usda"), options=StageOptions(variants=variants))


def test_time_code_and_named_camera():
    stage = new_stage()
    quad = unit_quad(stage, "/World/Mover")
    op = quad.AddTranslateOp()
    op.Set(Gf.Vec3d(0, 0, 0), 0.0)
    op.Set(Gf.Vec3d(10, 0, 0), 10.0)
    look_at_camera(stage, "/World/CamA", (0, 0, 5), (0, 0, 0))
    look_at_camera(stage, "/World/CamB", (5, 0, 0), (0, 0, 0))
    at5 = convert_stage(stage, StageOptions(time_code=5.0, camera="/World/CamB"))
    np.testing.assert_allclose(meshes(at5)["World_Mover"].positions[:, 0].mean(), 5.0, atol=1e-6)
    assert at5.camera.origin == pytest.approx((5, 0, 0)) and at5.cameras == ["/World/CamA", "/World/CamB"]
    assert convert_stage(stage).camera.origin == pytest.approx((0, 0, 5))
    with pytest.raises(SceneError, match=r"stage\.camera: no camera '/World/CamC'.*CamA"):
        convert_stage(stage, StageOptions(camera="/World/CamC"))


def test_purposes_visibility_instances_and_subdivision():
    stage = new_stage()
    for purpose in ("render", "proxy", "guide", "default"):
        quad = unit_quad(stage, f"/World/{purpose.capitalize()}")
        quad.CreatePurposeAttr(purpose)
    hidden = UsdGeom.Xform.Define(stage, "/World/Hidden")
    hidden.CreateVisibilityAttr("invisible")
    unit_quad(stage, "/World/Hidden/Child")
    proto = stage.CreateClassPrim("/Proto")
    add_mesh(stage, "/Proto/Tri", [(0, 0, 0), (1, 0, 0), (0, 1, 0)], [3], [0, 1, 2])
    for i in range(3):
        inst = UsdGeom.Xform.Define(stage, f"/World/Inst{i}")
        inst.AddTranslateOp().Set(Gf.Vec3d(5.0 * i, 0, 0))
        inst.GetPrim().GetInherits().AddInherit(proto.GetPath())
        inst.GetPrim().SetInstanceable(True)
    smooth = unit_quad(stage, "/World/Smooth")
    smooth.CreateSubdivisionSchemeAttr(UsdGeom.Tokens.catmullClark)
    conv = convert_stage(stage)
    names = set(meshes(conv))
    assert {"World_Render", "World_Default", "World_Smooth"} <= names
    assert not names & {"World_Proxy", "World_Guide", "World_Hidden_Child"}
    assert conv.counts["instance"] == 3
    assert sorted(n for n in names if n.startswith("World_Inst")) == [f"World_Inst{i}_Tri" for i in range(3)]
    np.testing.assert_allclose(meshes(conv)["World_Inst2_Tri"].positions.min(axis=0), [10, 0, 0])
    assert len(meshes(conv)["World_Smooth"].faces) == 8  # one Catmull-Clark level: 4 quads
    cage = convert_stage(stage, StageOptions(subdivision_level=0, purposes=["proxy"]))
    assert len(meshes(cage)["World_Smooth"].faces) == 2
    assert {"World_Proxy", "World_Default"} <= set(meshes(cage)) and "World_Render" not in meshes(cage)
    assert any("1 subdivision meshes render their control cage (stage.subdivision_level is 0; first: "
               "/World/Smooth)" in w for w in cage.warnings)


def test_unopenable_stage_is_a_scene_error(tmp_path):
    bad = tmp_path / "bad.usda"
    bad.write_text("#usda 1.0\ndef Xform \"World\" {\n")
    with pytest.raises(SceneError, match="cannot open USD stage"):
        load_scene(str(bad))


def test_slot_names_are_stable_across_referenced_copies(tmp_path):
    piece = new_stage(path=str(tmp_path / "pawn.usda"))
    bind(unit_quad(piece, "/World/Body"), add_material(piece, "White", (0.9, 0.9, 0.9)))
    piece.SetDefaultPrim(piece.GetPrimAtPath("/World"))
    piece.Save()
    board = new_stage(path=str(tmp_path / "board.usda"))
    for i in range(3):
        board.DefinePrim(f"/World/Pawn{i}").GetReferences().AddReference("./pawn.usda")
    UsdGeom.Xform.Define(board, "/World/Odd")
    odd = UsdShade.Material.Define(board, "/World/Odd/White")
    shader = UsdShade.Shader.Define(board, "/World/Odd/White/Surface")
    shader.CreateIdAttr("UsdPreviewSurface")
    odd.CreateSurfaceOutput().ConnectToSource(shader.ConnectableAPI(), "surface")
    bind(unit_quad(board, "/World/Odd/Plate", z=2.0), odd)
    board.Save()
    conv = load_scene(str(tmp_path / "board.usda"))
    # three copies of one material are one slot; a different material of the same name is named by path
    assert sorted(conv.slots) == ["World_Odd_White", "World_Pawn0_Looks_White"]
    assert any("2 different materials are named 'White'" in w for w in conv.warnings)
    plain = new_stage(path=str(tmp_path / "plain.usda"))
    for i in range(3):
        plain.DefinePrim(f"/World/Pawn{i}").GetReferences().AddReference("./pawn.usda")
    plain.Save()
    assert load_scene(str(tmp_path / "plain.usda")).slots == ["White"]


@pytest.mark.parametrize("what", ["transform", "points", "normals"])
def test_non_finite_values_name_the_prim(what):
    stage = new_stage()
    quad = unit_quad(stage, "/World/Bad")
    if what == "transform":
        quad.AddTranslateOp().Set(Gf.Vec3d(float("nan"), 0, 0))
    elif what == "points":
        quad.GetPointsAttr().Set([Gf.Vec3f(0, 0, 0), Gf.Vec3f(1, 0, 0), Gf.Vec3f(1, float("inf"), 0),
                                  Gf.Vec3f(0, 1, 0)])
    else:
        quad.CreateNormalsAttr([Gf.Vec3f(0, 0, float("nan"))] * 4)
    with pytest.raises(SceneError, match=rf"/World/Bad: .*non-finite {what}"):
        convert_stage(stage)


def test_invalid_up_axis_is_an_error():
    stage = new_stage()
    unit_quad(stage, "/World/Quad")
    stage.SetMetadata("upAxis", "X")
    with pytest.raises(SceneError, match=r"upAxis 'X' is not valid .*\"Y\" or \"Z\""):
        convert_stage(stage)
