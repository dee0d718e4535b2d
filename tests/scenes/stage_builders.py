"""Small USD stages authored in tests (metres unless the stage says otherwise)."""
from __future__ import annotations

from pxr import Gf, Sdf, Usd, UsdGeom, UsdShade


def new_stage(up_axis: str = "Y", meters_per_unit: float = 1.0, path: str | None = None) -> Usd.Stage:
    stage = Usd.Stage.CreateNew(path) if path else Usd.Stage.CreateInMemory()
    UsdGeom.SetStageUpAxis(stage, up_axis)
    UsdGeom.SetStageMetersPerUnit(stage, meters_per_unit)
    UsdGeom.Xform.Define(stage, "/World")
    return stage


def add_mesh(stage: Usd.Stage, path: str, points, counts, indices, **attrs) -> UsdGeom.Mesh:
    mesh = UsdGeom.Mesh.Define(stage, path)
    mesh.CreatePointsAttr([Gf.Vec3f(*p) for p in points])
    mesh.CreateFaceVertexCountsAttr(list(counts))
    mesh.CreateFaceVertexIndicesAttr(list(indices))
    mesh.CreateSubdivisionSchemeAttr("none")
    for name, value in attrs.items():
        mesh.GetPrim().GetAttribute(name).Set(value)
    return mesh


def add_material(stage: Usd.Stage, name: str, color=(0.5, 0.5, 0.5), metallic=0.0,
                 roughness=0.5) -> UsdShade.Material:
    material = UsdShade.Material.Define(stage, f"/World/Looks/{name}")
    shader = UsdShade.Shader.Define(stage, f"/World/Looks/{name}/Surface")
    shader.CreateIdAttr("UsdPreviewSurface")
    shader.CreateInput("diffuseColor", Sdf.ValueTypeNames.Color3f).Set(Gf.Vec3f(*color))
    shader.CreateInput("metallic", Sdf.ValueTypeNames.Float).Set(metallic)
    shader.CreateInput("roughness", Sdf.ValueTypeNames.Float).Set(roughness)
    material.CreateSurfaceOutput().ConnectToSource(shader.ConnectableAPI(), "surface")
    return material


def bind(prim_or_schema, material: UsdShade.Material) -> None:
    prim = prim_or_schema.GetPrim() if hasattr(prim_or_schema, "GetPrim") else prim_or_schema
    UsdShade.MaterialBindingAPI.Apply(prim).Bind(material)


def look_at_camera(stage: Usd.Stage, path: str, eye, target, focal=35.0, h_aperture=36.0,
                   v_aperture=24.0, up=(0, 1, 0)) -> UsdGeom.Camera:
    camera = UsdGeom.Camera.Define(stage, path)
    view = Gf.Matrix4d().SetLookAt(Gf.Vec3d(*eye), Gf.Vec3d(*target), Gf.Vec3d(*up))
    camera.AddTransformOp().Set(view.GetInverse())
    camera.CreateFocalLengthAttr(focal)
    camera.CreateHorizontalApertureAttr(h_aperture)
    camera.CreateVerticalApertureAttr(v_aperture)
    return camera


def unit_quad(stage: Usd.Stage, path: str, z: float = 0.0) -> UsdGeom.Mesh:
    """Quad in the local XY plane at height ``z``, counter-clockwise about +Z."""
    return add_mesh(stage, path, [(-1, -1, z), (1, -1, z), (1, 1, z), (-1, 1, z)], [4], [0, 1, 2, 3])


def textured_material(stage: Usd.Stage, name: str, file: str, color_space: str = "sRGB",
                      input_name: str = "diffuseColor", output: str = "rgb") -> UsdShade.Material:
    """A UsdPreviewSurface whose ``input_name`` reads ``file`` through UsdUVTexture (st)."""
    material = add_material(stage, name)
    surface = UsdShade.Shader(stage.GetPrimAtPath(f"/World/Looks/{name}/Surface"))
    reader = UsdShade.Shader.Define(stage, f"/World/Looks/{name}/St")
    reader.CreateIdAttr("UsdPrimvarReader_float2")
    reader.CreateInput("varname", Sdf.ValueTypeNames.Token).Set("st")
    tex = UsdShade.Shader.Define(stage, f"/World/Looks/{name}/Tex")
    tex.CreateIdAttr("UsdUVTexture")
    tex.CreateInput("file", Sdf.ValueTypeNames.Asset).Set(file)
    tex.CreateInput("sourceColorSpace", Sdf.ValueTypeNames.Token).Set(color_space)
    tex.CreateInput("st", Sdf.ValueTypeNames.Float2).ConnectToSource(
        reader.CreateOutput("result", Sdf.ValueTypeNames.Float2))
    kind = Sdf.ValueTypeNames.Float3 if output == "rgb" else Sdf.ValueTypeNames.Float
    surface.CreateInput(input_name, kind).ConnectToSource(tex.CreateOutput(output, kind))
    return material


def st_quad(stage: Usd.Stage, path: str, half: float = 1.0, z: float = 0.0) -> UsdGeom.Mesh:
    """Quad in the XY plane facing +Z with st (0, 0) at (-half, -half) and (1, 1) at (half, half)."""
    quad = add_mesh(stage, path, [(-half, -half, z), (half, -half, z), (half, half, z), (-half, half, z)],
                    [4], [0, 1, 2, 3])
    st = UsdGeom.PrimvarsAPI(quad).CreatePrimvar("st", Sdf.ValueTypeNames.TexCoord2fArray,
                                                 UsdGeom.Tokens.vertex)
    st.Set([Gf.Vec2f(0, 0), Gf.Vec2f(1, 0), Gf.Vec2f(1, 1), Gf.Vec2f(0, 1)])
    return quad
