"""Material conversion: texture lookups (rendered), colour spaces, UV transforms, normal maps,
glass, emission, MaterialX approximation and the displayColor fallback."""
from __future__ import annotations

import mitsuba as mi
import numpy as np
import pytest
from PIL import Image
from pxr import Gf, Sdf, UsdGeom, UsdLux, UsdShade

from pipeline.core.tonemap import srgb_oetf
from pipeline.scenes.converted import TextureRef
from pipeline.scenes.mitsuba import build_scene
from pipeline.scenes.usd import convert_stage
from tests.scenes.stage_builders import add_material, bind, look_at_camera, new_stage, st_quad, textured_material

#: 2 x 2 texture: top row red, green; bottom row blue, white (linear values).
QUADRANTS = np.array([[[0.8, 0.1, 0.1], [0.1, 0.8, 0.1]], [[0.1, 0.1, 0.8], [0.9, 0.9, 0.9]]])
ALBEDO = {"type": "aov", "aovs": "albedo:albedo"}


def write_srgb(path, linear: np.ndarray) -> str:
    Image.fromarray(np.rint(255 * srgb_oetf(linear)).astype(np.uint8)).save(path)
    return str(path)


def quad_scene(tmp_path, material_factory):
    stage = new_stage(path=str(tmp_path / "scene.usda"))
    quad = st_quad(stage, "/World/Quad")
    bind(quad, material_factory(stage))
    look_at_camera(stage, "/World/Camera", (0, 0, 2.0), (0, 0, 0), focal=40.0, h_aperture=36.0, v_aperture=36.0)
    light = UsdLux.DomeLight.Define(stage, "/World/Sky")
    light.CreateIntensityAttr(1.0)
    stage.Save()
    return stage


def test_texture_lookup_renders_the_quadrants(tmp_path):
    file = write_srgb(tmp_path / "quad.png", QUADRANTS.repeat(8, axis=0).repeat(8, axis=1))  # 16 x 16
    stage = quad_scene(tmp_path, lambda s: textured_material(s, "paint", file))
    conv = convert_stage(stage)
    assert conv.warnings == []
    assert isinstance(conv.scene_dict["paint"].base_color, TextureRef)
    img = np.array(mi.render(build_scene(conv, 8, 8, ALBEDO), spp=4))[..., -3:]
    # the quad fills the view: image top-left = texture top-left (st (0, 1) at the top)
    for (row, col), rgb in {(1, 1): QUADRANTS[0, 0], (1, 6): QUADRANTS[0, 1],
                            (6, 1): QUADRANTS[1, 0], (6, 6): QUADRANTS[1, 1]}.items():
        np.testing.assert_allclose(img[row, col], rgb, atol=0.02)


def test_raw_channel_scale_bias_and_uv_transform(tmp_path):
    from pipeline.scenes.slots import base_state

    gray = np.zeros((2, 2, 3))
    gray[..., 1] = [[0.2, 0.4], [0.6, 0.8]]
    Image.fromarray(np.rint(255 * gray).astype(np.uint8)).save(tmp_path / "rough.png")

    def factory(stage):
        material = textured_material(stage, "m", str(tmp_path / "rough.png"), "raw", "roughness", "g")
        tex = UsdShade.Shader(stage.GetPrimAtPath("/World/Looks/m/Tex"))
        tex.CreateInput("scale", Sdf.ValueTypeNames.Float4).Set(Gf.Vec4f(0.5, 0.5, 0.5, 1))
        tex.CreateInput("bias", Sdf.ValueTypeNames.Float4).Set(Gf.Vec4f(0.1, 0.1, 0.1, 0))
        xf = UsdShade.Shader.Define(stage, "/World/Looks/m/Tile")
        xf.CreateIdAttr("UsdTransform2d")
        xf.CreateInput("scale", Sdf.ValueTypeNames.Float2).Set(Gf.Vec2f(2, 4))
        reader = UsdShade.Shader(stage.GetPrimAtPath("/World/Looks/m/St"))
        xf.CreateInput("in", Sdf.ValueTypeNames.Float2).ConnectToSource(reader.GetOutput("result"))
        tex.GetInput("st").ConnectToSource(xf.CreateOutput("result", Sdf.ValueTypeNames.Float2))
        return material

    conv = convert_stage(quad_scene(tmp_path, factory))
    state = base_state(conv.scene_dict["m"])
    data, to_uv = state.roughness
    np.testing.assert_allclose(data[..., 0], 0.5 * np.round(gray[..., 1] * 255) / 255 + 0.1, atol=1e-6)
    # Mitsuba uv = (s, 1 - t): st' = diag(2, 4) st becomes u' = 2u, v' = 4v - 3
    np.testing.assert_allclose(to_uv, [[2, 0, 0], [0, 4, -3], [0, 0, 1]], atol=1e-6)


def test_normal_map_glass_emission_and_clearcoat(tmp_path):
    flat = np.full((2, 2, 3), [0.5, 0.5, 1.0])
    Image.fromarray(np.rint(255 * flat).astype(np.uint8)).save(tmp_path / "n.png")

    def factory(stage):
        material = textured_material(stage, "bumpy", str(tmp_path / "n.png"), "raw", "normal")
        surface = UsdShade.Shader(stage.GetPrimAtPath("/World/Looks/bumpy/Surface"))
        surface.CreateInput("clearcoat", Sdf.ValueTypeNames.Float).Set(1.0)
        surface.CreateInput("clearcoatRoughness", Sdf.ValueTypeNames.Float).Set(0.2)
        return material

    stage = quad_scene(tmp_path, factory)
    glass = add_material(stage, "glass")
    glass_surface = UsdShade.Shader(stage.GetPrimAtPath("/World/Looks/glass/Surface"))
    glass_surface.CreateInput("opacity", Sdf.ValueTypeNames.Float).Set(0.0)
    glass_surface.CreateInput("ior", Sdf.ValueTypeNames.Float).Set(1.33)
    bind(st_quad(stage, "/World/Pane", z=0.5), glass)
    glow = add_material(stage, "glow")
    UsdShade.Shader(stage.GetPrimAtPath("/World/Looks/glow/Surface")).CreateInput(
        "emissiveColor", Sdf.ValueTypeNames.Color3f).Set(Gf.Vec3f(2, 1, 0))
    bind(st_quad(stage, "/World/Panel", half=0.2, z=1.0), glow)
    conv = convert_stage(stage)
    assert conv.warnings == []
    bumpy, pane, panel = conv.scene_dict["bumpy"], conv.scene_dict["glass"], conv.scene_dict["glow"]
    assert isinstance(bumpy.normal_map, TextureRef)
    assert (bumpy.clearcoat, bumpy.clearcoat_gloss) == (1.0, pytest.approx(0.8))
    assert (pane.spec_trans, pane.eta) == (1.0, pytest.approx(1.33))
    assert panel.emission == (2.0, 1.0, 0.0)
    scene = build_scene(conv, 8, 8, {"type": "path", "max_depth": 4})
    params = mi.traverse(scene)
    assert "bumpy.nested_bsdf.base_color.data" in params and "bumpy.normalmap.data" in params
    emitters = [s for s in scene.shapes() if s.emitter() is not None]
    assert [s.id() for s in emitters] == ["World_Panel"]
    assert np.isfinite(np.array(mi.render(scene, spp=2))).all()


def test_materialx_is_approximated_and_unknown_shaders_fall_back(tmp_path):
    stage = new_stage()
    mtlx = UsdShade.Material.Define(stage, "/World/Looks/mtlx")
    shader = UsdShade.Shader.Define(stage, "/World/Looks/mtlx/Std")
    shader.CreateIdAttr("ND_standard_surface_surfaceshader")
    shader.CreateInput("base_color", Sdf.ValueTypeNames.Color3f).Set(Gf.Vec3f(0.5, 0.2, 0.1))
    shader.CreateInput("base", Sdf.ValueTypeNames.Float).Set(0.8)
    shader.CreateInput("metalness", Sdf.ValueTypeNames.Float).Set(1.0)
    shader.CreateInput("transmission", Sdf.ValueTypeNames.Float).Set(0.0)
    mtlx.CreateSurfaceOutput("mtlx").ConnectToSource(shader.ConnectableAPI(), "out")
    bind(st_quad(stage, "/World/A"), mtlx)
    odd = UsdShade.Material.Define(stage, "/World/Looks/odd")
    other = UsdShade.Shader.Define(stage, "/World/Looks/odd/Osl")
    other.CreateIdAttr("SomeStudioShader")
    odd.CreateSurfaceOutput().ConnectToSource(other.ConnectableAPI(), "out")
    quad = st_quad(stage, "/World/B")
    bind(quad, odd)
    UsdGeom.Gprim(quad).CreateDisplayColorPrimvar(UsdGeom.Tokens.vertex).Set(
        [Gf.Vec3f(1, 0, 0), Gf.Vec3f(1, 0, 0), Gf.Vec3f(0, 0, 1), Gf.Vec3f(0, 0, 1)])
    conv = convert_stage(stage)
    approx = conv.scene_dict["mtlx"]
    assert approx.base_color == pytest.approx((0.4, 0.16, 0.08)) and approx.metallic == 1.0
    assert approx.source == "MaterialX ND_standard_surface_surfaceshader"
    fallback = conv.scene_dict["World_B"]
    assert fallback.slot == "displayColor"  # per-vertex colours, read through a mesh attribute
    np.testing.assert_allclose(np.sort(fallback.colors[:, 0]), [0, 0, 1, 1])
    assert conv.scene_dict["displayColor"].base_color.fallback == pytest.approx((0.5, 0.0, 0.5))
    assert "found SomeStudioShader" in "\n".join(conv.warnings)


def _reader(stage, name: str, varname: str, kind: str = "float3"):
    reader = UsdShade.Shader.Define(stage, f"/World/Looks/{name}/Reader")
    reader.CreateIdAttr(f"UsdPrimvarReader_{kind}")
    reader.CreateInput("varname", Sdf.ValueTypeNames.Token).Set(varname)
    return reader.CreateOutput("result", Sdf.ValueTypeNames.Float3)


def test_primvar_reader_colours_render_per_vertex(tmp_path):
    def factory(stage):
        material = add_material(stage, "painted")
        surface = UsdShade.Shader(stage.GetPrimAtPath("/World/Looks/painted/Surface"))
        surface.GetInput("diffuseColor").ConnectToSource(_reader(stage, "painted", "tint"))
        return material

    stage = quad_scene(tmp_path, factory)
    tint = UsdGeom.PrimvarsAPI(stage.GetPrimAtPath("/World/Quad")).CreatePrimvar(
        "tint", Sdf.ValueTypeNames.Color3fArray, UsdGeom.Tokens.vertex)
    tint.Set([Gf.Vec3f(0.8, 0.1, 0.1), Gf.Vec3f(0.8, 0.1, 0.1), Gf.Vec3f(0.1, 0.1, 0.8), Gf.Vec3f(0.1, 0.1, 0.8)])
    conv = convert_stage(stage)
    assert conv.scene_dict["painted"].base_color.name == "tint"
    img = np.array(mi.render(build_scene(conv, 8, 8, ALBEDO), spp=4))[..., -3:]
    assert img[7, 4, 0] > 0.6 > img[7, 4, 2] and img[0, 4, 2] > 0.6 > img[0, 4, 0]  # bottom red, top blue


def test_alpha_cutout_shows_what_is_behind(tmp_path):
    rgba = np.zeros((16, 16, 4), np.uint8)
    rgba[:, 8:, 3] = 255  # left half transparent
    Image.fromarray(rgba, "RGBA").save(tmp_path / "leaf.png")

    def factory(stage):
        material = textured_material(stage, "leaf", str(tmp_path / "leaf.png"), "raw", "opacity", "a")
        surface = UsdShade.Shader(stage.GetPrimAtPath("/World/Looks/leaf/Surface"))
        surface.GetInput("diffuseColor").Set(Gf.Vec3f(0.0, 0.0, 0.0))
        surface.CreateInput("opacityThreshold", Sdf.ValueTypeNames.Float).Set(0.5)
        return material

    conv = convert_stage(quad_scene(tmp_path, factory))
    leaf = conv.scene_dict["leaf"]
    assert leaf.masked() and leaf.opacity.channels == "a" and leaf.spec_trans == 0.0
    img = np.array(mi.render(build_scene(conv, 8, 8, {"type": "path", "max_depth": 4}), spp=16))[..., :3]
    assert img[:, :3].mean() > 0.9 and img[:, 5:].mean() < 0.05  # the sky through the hole; a black leaf


def test_emissive_texture_glows_and_constant_opacity_is_glass(tmp_path):
    glow = np.zeros((16, 16, 3))
    glow[:, :8] = 1.0  # left half emits
    file = write_srgb(tmp_path / "glow.png", glow)

    def factory(stage):
        material = textured_material(stage, "sign", file, "raw", "emissiveColor")
        surface = UsdShade.Shader(stage.GetPrimAtPath("/World/Looks/sign/Surface"))
        surface.GetInput("diffuseColor").Set(Gf.Vec3f(0.0, 0.0, 0.0))
        return material

    stage = quad_scene(tmp_path, factory)
    stage.RemovePrim("/World/Sky")
    pane = add_material(stage, "pane")
    UsdShade.Shader(stage.GetPrimAtPath("/World/Looks/pane/Surface")).CreateInput(
        "opacity", Sdf.ValueTypeNames.Float).Set(0.2)
    bind(st_quad(stage, "/World/Pane", half=0.01, z=-1.0), pane)
    conv = convert_stage(stage)
    assert isinstance(conv.scene_dict["sign"].emission, TextureRef) and not conv.has_lights()  # a sign lights nothing
    assert conv.scene_dict["pane"].spec_trans == pytest.approx(0.8) and not conv.scene_dict["pane"].masked()
    img = np.array(mi.render(build_scene(conv, 8, 8, {"type": "path", "max_depth": 2}), spp=4))[..., :3]
    assert img[:, :3].mean() > 0.9 and img[:, 5:].max() < 0.01
