"""MaterialX documents referenced from USD: read with the materialx package, node graphs
(image, multiply) evaluated onto the principled slot, ignored inputs named, an unreadable
document in an unselected variant ignored and in a selected one a warning, never fatal."""
from __future__ import annotations

import mitsuba as mi
import numpy as np
import pytest
from PIL import Image
from pxr import UsdGeom, UsdLux, UsdShade

from pipeline.scenes import load_scene
from pipeline.scenes.converted import TextureRef
from pipeline.scenes.mitsuba import build_scene
from schemas.spec import StageOptions
from tests.scenes.stage_builders import bind, look_at_camera, new_stage, st_quad

DOCUMENT = """<?xml version="1.0"?>
<materialx version="1.38">
  <nodegraph name="NG_wood">
    <image name="tex" type="color3">
      <input name="file" type="filename" value="textures/wood.png" colorspace="srgb_texture" />
    </image>
    <multiply name="tint" type="color3">
      <input name="in1" type="color3" nodename="tex" />
      <input name="in2" type="float" value="0.5" />
    </multiply>
    <output name="out_color" type="color3" nodename="tint" />
  </nodegraph>
  <standard_surface name="SR_wood" type="surfaceshader">
    <input name="base_color" type="color3" nodegraph="NG_wood" output="out_color" />
    <input name="specular_roughness" type="float" value="0.7" />
    <input name="sheen" type="float" value="0.4" />
  </standard_surface>
  <surfacematerial name="Wood" type="material">
    <input name="surfaceshader" type="surfaceshader" nodename="SR_wood" />
  </surfacematerial>
  <open_pbr_surface name="SR_glass" type="surfaceshader">
    <input name="transmission_weight" type="float" value="1.0" />
    <input name="specular_ior" type="float" value="1.45" />
  </open_pbr_surface>
  <surfacematerial name="Glass" type="material">
    <input name="surfaceshader" type="surfaceshader" nodename="SR_glass" />
  </surfacematerial>
</materialx>
"""


@pytest.fixture
def mtlx_scene(tmp_path):
    """scene.usda: a quad whose material references Wood in looks.mtlx, a second quad with
    Glass, and a 'look' variant set whose 'broken' variant references an unreadable document."""
    (tmp_path / "textures").mkdir()
    Image.fromarray(np.full((4, 4, 3), 255, np.uint8)).save(tmp_path / "textures" / "wood.png")
    (tmp_path / "looks.mtlx").write_text(DOCUMENT)
    (tmp_path / "broken.mtlx").write_text("<materialx version=")
    stage = new_stage(path=str(tmp_path / "scene.usda"))
    for name in ("Wood", "Glass"):
        material = stage.DefinePrim(f"/World/Looks/{name}")
        material.GetReferences().AddReference("./looks.mtlx", f"/MaterialX/Materials/{name}")
    quad = st_quad(stage, "/World/Board")
    glass = st_quad(stage, "/World/Pane", half=0.2, z=0.5)
    bind(quad, UsdShade.Material(stage.GetPrimAtPath("/World/Looks/Wood")))
    bind(glass, UsdShade.Material(stage.GetPrimAtPath("/World/Looks/Glass")))
    holder = UsdGeom.Xform.Define(stage, "/World/Holder").GetPrim()
    sets = holder.GetVariantSets().AddVariantSet("look")
    sets.AddVariant("plain")
    sets.AddVariant("broken")
    sets.SetVariantSelection("broken")
    with sets.GetVariantEditContext():
        stage.DefinePrim("/World/Holder/Odd").GetReferences().AddReference("./broken.mtlx", "/MaterialX/Materials/X")
    sets.SetVariantSelection("plain")
    look_at_camera(stage, "/World/Camera", (0, 0, 2.0), (0, 0, 0), focal=40.0, h_aperture=36.0, v_aperture=36.0)
    UsdLux.DomeLight.Define(stage, "/World/Sky").CreateIntensityAttr(1.0)
    stage.Save()
    return tmp_path / "scene.usda"


def test_mtlx_network_maps_onto_the_principled_slot_and_renders(mtlx_scene):
    conv = load_scene(str(mtlx_scene))
    wood, glass = conv.scene_dict["Wood"], conv.scene_dict["Glass"]
    assert isinstance(wood.base_color, TextureRef) and wood.base_color.color_space == "sRGB"
    assert wood.base_color.scale == pytest.approx((0.5, 0.5, 0.5)) and wood.roughness == pytest.approx(0.7)
    assert glass.spec_trans == 1.0 and glass.eta == pytest.approx(1.45)
    assert any("MaterialX input sheen = 0.4 ignored" in w for w in conv.warnings)
    assert not any("broken.mtlx" in w for w in conv.warnings)  # only in the unselected variant
    albedo = {"type": "aov", "aovs": "albedo:albedo"}
    img = np.array(mi.render(build_scene(conv, 8, 8, albedo), spp=4))[..., -3:]
    np.testing.assert_allclose(img[1, 1], [0.5, 0.5, 0.5], atol=0.02)  # white texture x 0.5


def test_unreadable_mtlx_in_the_selected_variant_is_a_warning(mtlx_scene):
    conv = load_scene(str(mtlx_scene), options=StageOptions(variants={"/World/Holder": {"look": "broken"}}))
    assert any("MaterialX document skipped" in w and "broken.mtlx" in w and "scene.usda" in w
               for w in conv.warnings)
    assert conv.stage_record["variants"]["/World/Holder"] == {"look": "broken"}
