"""Scene references: built-in names, paths, and confinement to a root directory."""
from __future__ import annotations

import pytest
from pxr import Sdf, UsdShade

from pipeline.scenes import SceneError, load_scene
from tests.scenes.stage_builders import add_material, bind, new_stage, unit_quad


def write_quad_stage(path, sublayer: str | None = None, reference: str | None = None,
                     texture: str | None = None) -> None:
    stage = new_stage(path=str(path))
    bind(unit_quad(stage, "/World/Quad"), add_material(stage, "paint"))
    if sublayer:
        stage.GetRootLayer().subLayerPaths.append(sublayer)
    if reference:
        stage.DefinePrim("/World/Ref").GetReferences().AddReference(reference)
    if texture:
        tex = UsdShade.Shader.Define(stage, "/World/Looks/paint/Tex")
        tex.CreateIdAttr("UsdUVTexture")
        tex.CreateInput("file", Sdf.ValueTypeNames.Asset).Set(texture)
    stage.Save()


@pytest.fixture
def tree(tmp_path):
    root = tmp_path / "root"
    root.mkdir()
    write_quad_stage(tmp_path / "outside.usda")
    (tmp_path / "secret.png").write_bytes(b"not an image")
    return root


def test_unknown_name_lists_builtins():
    with pytest.raises(SceneError, match=r"unknown scene 'no_such_room'.*living_room.*pass a path"):
        load_scene("no_such_room")


def test_missing_file(tmp_path):
    with pytest.raises(SceneError, match=r"missing\.usda not found.*living_room"):
        load_scene(str(tmp_path / "missing.usda"))


def test_path_inside_root_loads(tree):
    write_quad_stage(tree / "inside.usda")
    conv = load_scene("inside.usda", root=tree)
    assert conv.slots == ["paint"]


@pytest.mark.parametrize("ref", ["../outside.usda", "ABSOLUTE"])
def test_scene_outside_root_is_refused(tree, ref):
    ref = str(tree.parent / "outside.usda") if ref == "ABSOLUTE" else ref
    with pytest.raises(SceneError, match=r"outside\.usda.*outside the scene root .*root") as err:
        load_scene(ref, root=tree)
    assert str(tree.resolve()) in str(err.value)


@pytest.mark.parametrize("kind", ["sublayer", "reference", "texture"])
def test_asset_outside_root_is_refused(tree, kind):
    target = "../secret.png" if kind == "texture" else "../outside.usda"
    write_quad_stage(tree / "scene.usda", **{kind: target})
    with pytest.raises(SceneError, match=rf"{target.replace('.', '[.]')}.*outside the scene root"):
        load_scene("scene.usda", root=tree)


def test_scene_directory_is_the_default_root(tree):
    write_quad_stage(tree / "scene.usda", texture="../secret.png")
    with pytest.raises(SceneError, match=r"secret\.png.*outside the scene root"):
        load_scene(str(tree / "scene.usda"))
