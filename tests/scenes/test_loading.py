"""Opening a space's scene: relative paths against the space file, scene_root for assets that
reach ../ siblings, missing layers named with their referencing layer, .usdz packages, the
default sky of unlit stages and the recorded stage options."""
from __future__ import annotations

import numpy as np
import pytest
import yaml
from PIL import Image
from pxr import UsdShade, UsdUtils

from pipeline.scenes import SceneError, load_scene, load_space_scene
from pipeline.scenes.converted import EnvironmentData, MeshData, TextureRef
from schemas.io import load
from tests.scenes.stage_builders import bind, new_stage, st_quad, textured_material, unit_quad


def write_space(path, scene: str, **extra) -> None:
    doc = {"kind": "perturbation_space", "scene": scene, "hotspots": [[0, 0, 0]],
           "camera_boxes": [{"min": [0, 0, 3], "max": [0, 0, 3]}], **extra}
    path.write_text(yaml.safe_dump(doc))


@pytest.fixture
def project(tmp_path):
    """assets/props/chair.usda; assets/rooms/room.usda references ../props/chair.usda (a ../
    sibling) and has no lights; spaces/room.yaml names the room relative to itself."""
    (tmp_path / "assets" / "props").mkdir(parents=True)
    (tmp_path / "assets" / "rooms").mkdir()
    (tmp_path / "spaces").mkdir()
    chair = new_stage(path=str(tmp_path / "assets" / "props" / "chair.usda"))
    unit_quad(chair, "/World/Seat")
    chair.SetDefaultPrim(chair.GetPrimAtPath("/World"))
    chair.Save()
    room = new_stage(path=str(tmp_path / "assets" / "rooms" / "room.usda"))
    unit_quad(room, "/World/Floor")
    room.DefinePrim("/World/Chair").GetReferences().AddReference("../props/chair.usda")
    room.Save()
    return tmp_path


def test_relative_scene_and_scene_root_resolve_against_the_space_file(project, monkeypatch):
    monkeypatch.chdir(project / "assets")  # the current directory must not matter
    write_space(project / "spaces" / "room.yaml", "../assets/rooms/room.usda")
    with pytest.raises(SceneError, match=r"chair\.usda.*outside the scene root .*rooms.*set scene_root"):
        load_space_scene(load(project / "spaces" / "room.yaml"))
    write_space(project / "spaces" / "room.yaml", "../assets/rooms/room.usda", scene_root="../assets")
    space = load(project / "spaces" / "room.yaml")
    assert space.scene == str(project / "assets" / "rooms" / "room.usda")
    conv = load_space_scene(space)
    assert {"World_Floor", "World_Chair_Seat"} <= set(conv.scene_dict)
    record = conv.stage_record
    assert record["scene_root"] == str((project / "assets").resolve()) and record["default_sky"] is True


def test_unlit_stage_gets_the_default_sky_with_a_warning(project):
    conv = load_scene(str(project / "assets" / "props" / "chair.usda"))
    assert isinstance(conv.scene_dict["default_sky"], EnvironmentData) and conv.environment_key() == "default_sky"
    assert any("default sky" in w for w in conv.warnings)


def test_missing_layer_names_the_referencing_layer(project):
    (project / "assets" / "props" / "chair.usda").unlink()
    with pytest.raises(SceneError, match=r"missing layer '\.\./props/chair\.usda' \(looked for .*props/chair\.usda\), "
                                         r"referenced from .*rooms/room\.usda"):
        load_scene(str(project / "assets" / "rooms" / "room.usda"), root=project / "assets")


def test_usdz_package_with_a_texture(tmp_path):
    Image.fromarray(np.full((2, 2, 3), [255, 0, 0], np.uint8)).save(tmp_path / "red.png")
    stage = new_stage(path=str(tmp_path / "crate.usda"))
    bind(st_quad(stage, "/World/Lid"), textured_material(stage, "paint", "./red.png"))
    stage.Save()
    assert UsdUtils.CreateNewUsdzPackage(str(tmp_path / "crate.usda"), str(tmp_path / "crate.usdz"))
    (tmp_path / "red.png").unlink()
    (tmp_path / "crate.usda").unlink()
    conv = load_scene(str(tmp_path / "crate.usdz"))
    texture = conv.scene_dict["paint"].base_color
    assert isinstance(texture, TextureRef) and texture.path.endswith("crate.usdz[red.png]")
    from pipeline.scenes.slots import base_state

    np.testing.assert_allclose(base_state(conv.scene_dict["paint"]).base_color[0][0, 0], [1, 0, 0], atol=1e-3)
    assert isinstance(conv.scene_dict["World_Lid"], MeshData)


def test_unselected_missing_layer_is_ignored(tmp_path):
    stage = new_stage(path=str(tmp_path / "scene.usda"))
    unit_quad(stage, "/World/Floor")
    holder = stage.DefinePrim("/World/Prop")
    sets = holder.GetVariantSets().AddVariantSet("kind")
    sets.AddVariant("none")
    sets.AddVariant("lamp")
    sets.SetVariantSelection("lamp")
    with sets.GetVariantEditContext():
        holder.GetReferences().AddReference("./lamp.usda")
    sets.SetVariantSelection("none")
    UsdShade.Material.Define(stage, "/World/Looks/unused")
    stage.Save()
    assert "World_Floor" in load_scene(str(tmp_path / "scene.usda")).scene_dict
    from schemas.spec import StageOptions

    with pytest.raises(SceneError, match=r"missing layer '\./lamp\.usda'.*referenced from .*scene\.usda"):
        load_scene(str(tmp_path / "scene.usda"), options=StageOptions(variants={"/World/Prop": {"kind": "lamp"}}))
