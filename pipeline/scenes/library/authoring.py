"""Helpers that author the built-in scenes as USD (stage units; metres unless a scene says
otherwise): stages, UsdPreviewSurface materials with procedural texture files written next to
the scene, meshes with UVs in metres, boxes, transforms, cameras and a sky with its sun."""
from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import OpenEXR
from PIL import Image
from pxr import Gf, Sdf, Usd, UsdGeom, UsdLux, UsdShade

from pipeline.core.tonemap import srgb_oetf
from pipeline.scenes import procedural
from pipeline.scenes.procedural import Pattern

TEXTURE_DIR = "textures"
# Unit-cube corners and faces, counter-clockwise seen from outside, with their normals.
CORNERS = [(-1, -1, -1), (1, -1, -1), (1, 1, -1), (-1, 1, -1),
           (-1, -1, 1), (1, -1, 1), (1, 1, 1), (-1, 1, 1)]
FACES = {"-z": ([0, 3, 2, 1], (0, 0, -1)), "+z": ([4, 5, 6, 7], (0, 0, 1)),
         "-x": ([0, 4, 7, 3], (-1, 0, 0)), "+x": ([1, 2, 6, 5], (1, 0, 0)),
         "-y": ([0, 1, 5, 4], (0, -1, 0)), "+y": ([3, 7, 6, 2], (0, 1, 0))}


def new_stage(up_axis: str = "Y", meters_per_unit: float = 1.0) -> Usd.Stage:
    """In-memory stage with a default prim ``/World`` and a ``/World/Looks`` scope."""
    stage = Usd.Stage.CreateInMemory()
    UsdGeom.SetStageUpAxis(stage, up_axis)
    UsdGeom.SetStageMetersPerUnit(stage, meters_per_unit)
    stage.SetDefaultPrim(UsdGeom.Xform.Define(stage, "/World").GetPrim())
    UsdGeom.Scope.Define(stage, "/World/Looks")
    return stage


def save(stage: Usd.Stage, directory: Path) -> Path:
    """Export the stage as ``directory/scene.usda``."""
    path = Path(directory) / "scene.usda"
    stage.GetRootLayer().Export(str(path))
    return path


def write_png(directory: Path, name: str, linear: np.ndarray, srgb: bool = True) -> str:
    """Write (H, W, C) linear values in [0, 1] as an 8-bit PNG (sRGB-encoded when ``srgb``);
    returns the path relative to the scene directory."""
    rel = f"./{TEXTURE_DIR}/{name}.png"
    (Path(directory) / TEXTURE_DIR).mkdir(exist_ok=True)
    values = srgb_oetf(np.clip(linear, 0.0, 1.0)) if srgb else np.clip(linear, 0.0, 1.0)
    pixels = np.rint(255.0 * values).astype(np.uint8)
    Image.fromarray(pixels[..., 0] if pixels.shape[-1] == 1 else pixels).save(Path(directory) / rel)
    return rel


def write_exr(directory: Path, name: str, linear: np.ndarray) -> str:
    """Write (H, W, 3) linear radiance as a float OpenEXR file; returns its relative path."""
    rel = f"./{TEXTURE_DIR}/{name}.exr"
    (Path(directory) / TEXTURE_DIR).mkdir(exist_ok=True)
    channels = {c: np.ascontiguousarray(linear[..., i], dtype=np.float32) for i, c in enumerate("RGB")}
    with OpenEXR.File({"compression": OpenEXR.ZIP_COMPRESSION, "type": OpenEXR.scanlineimage},
                      channels) as f:
        f.write(str(Path(directory) / rel))
    return rel


def _uv_source(stage: Usd.Stage, material: UsdShade.Material, tile_m) -> UsdShade.Shader:
    """The material's st reader, through a UsdTransform2d scaling st by 1 / ``tile_m``."""
    base = material.GetPath()
    transform = UsdShade.Shader.Get(stage, base.AppendChild("tiling"))
    if transform:
        return transform
    reader = UsdShade.Shader.Define(stage, base.AppendChild("uv"))
    reader.CreateIdAttr("UsdPrimvarReader_float2")
    reader.CreateInput("varname", Sdf.ValueTypeNames.Token).Set("st")
    reader.CreateOutput("result", Sdf.ValueTypeNames.Float2)
    transform = UsdShade.Shader.Define(stage, base.AppendChild("tiling"))
    transform.CreateIdAttr("UsdTransform2d")
    transform.CreateInput("in", Sdf.ValueTypeNames.Float2).ConnectToSource(reader.ConnectableAPI(), "result")
    transform.CreateInput("scale", Sdf.ValueTypeNames.Float2).Set(Gf.Vec2f(1.0 / tile_m[0], 1.0 / tile_m[1]))
    transform.CreateOutput("result", Sdf.ValueTypeNames.Float2)
    return transform


def _texture_input(stage: Usd.Stage, material: UsdShade.Material, shader: UsdShade.Shader,
                   name: str, file: str, channel: str, raw: bool, tile_m) -> None:
    base = material.GetPath()
    uv = _uv_source(stage, material, tile_m)
    tex = UsdShade.Shader.Define(stage, base.AppendChild(f"{name}_tex"))
    tex.CreateIdAttr("UsdUVTexture")
    tex.CreateInput("file", Sdf.ValueTypeNames.Asset).Set(file)
    tex.CreateInput("sourceColorSpace", Sdf.ValueTypeNames.Token).Set("raw" if raw else "sRGB")
    tex.CreateInput("wrapS", Sdf.ValueTypeNames.Token).Set("repeat")
    tex.CreateInput("wrapT", Sdf.ValueTypeNames.Token).Set("repeat")
    tex.CreateInput("st", Sdf.ValueTypeNames.Float2).ConnectToSource(uv.ConnectableAPI(), "result")
    kind = Sdf.ValueTypeNames.Float3 if channel == "rgb" else Sdf.ValueTypeNames.Float
    out = tex.CreateOutput(channel, kind)
    value_type = Sdf.ValueTypeNames.Color3f if channel == "rgb" else Sdf.ValueTypeNames.Float
    shader.CreateInput(name, value_type).ConnectToSource(out)


def material(stage: Usd.Stage, name: str, color=(0.5, 0.5, 0.5), roughness: float = 0.5,
             metallic: float = 0.0, color_file: str | None = None, roughness_file: str | None = None,
             tile_m=(1.0, 1.0), **inputs) -> UsdShade.Material:
    """UsdPreviewSurface material ``/World/Looks/<name>``; ``color_file`` / ``roughness_file``
    (relative texture paths, one image per ``tile_m`` UV units through a UsdTransform2d) replace
    the constants; ``inputs`` sets further float or colour inputs (e.g. opacity, ior)."""
    mat = UsdShade.Material.Define(stage, f"/World/Looks/{name}")
    shader = UsdShade.Shader.Define(stage, f"/World/Looks/{name}/Surface")
    shader.CreateIdAttr("UsdPreviewSurface")
    if color_file:
        _texture_input(stage, mat, shader, "diffuseColor", color_file, "rgb", False, tile_m)
    else:
        shader.CreateInput("diffuseColor", Sdf.ValueTypeNames.Color3f).Set(Gf.Vec3f(*color))
    if roughness_file:
        _texture_input(stage, mat, shader, "roughness", roughness_file, "r", True, tile_m)
    else:
        shader.CreateInput("roughness", Sdf.ValueTypeNames.Float).Set(roughness)
    shader.CreateInput("metallic", Sdf.ValueTypeNames.Float).Set(metallic)
    for key, value in inputs.items():
        if isinstance(value, tuple):
            shader.CreateInput(key, Sdf.ValueTypeNames.Color3f).Set(Gf.Vec3f(*value))
        else:
            shader.CreateInput(key, Sdf.ValueTypeNames.Float).Set(value)
    mat.CreateSurfaceOutput().ConnectToSource(shader.ConnectableAPI(), "surface")
    return mat


def textured(stage, directory: Path, name: str, pattern: Pattern, rough_map: bool = False,
             **inputs):
    """A material whose colour (and optionally roughness) come from ``pattern`` written as PNGs."""
    files = {"color_file": write_png(directory, name, pattern.albedo), "tile_m": pattern.tile_m}
    if rough_map:
        files["roughness_file"] = write_png(directory, f"{name}_rough", pattern.roughness, srgb=False)
    else:
        inputs.setdefault("roughness", float(pattern.roughness.mean()))
    return material(stage, name, **files, **inputs)


def bind(prim, mat: UsdShade.Material) -> None:
    UsdShade.MaterialBindingAPI.Apply(prim.GetPrim()).Bind(mat)


def mesh(stage: Usd.Stage, path: str, points, faces: list[list[int]], mat: UsdShade.Material,
         uvs=None) -> UsdGeom.Mesh:
    """Polygon mesh (no subdivision) bound to ``mat``; ``uvs`` per point (vertex ``st``)."""
    m = UsdGeom.Mesh.Define(stage, path)
    m.CreatePointsAttr([Gf.Vec3f(*p) for p in points])
    m.CreateFaceVertexCountsAttr([len(f) for f in faces])
    m.CreateFaceVertexIndicesAttr([i for f in faces for i in f])
    m.CreateSubdivisionSchemeAttr(UsdGeom.Tokens.none)
    if uvs is not None:
        st = UsdGeom.PrimvarsAPI(m).CreatePrimvar("st", Sdf.ValueTypeNames.TexCoord2fArray,
                                                  UsdGeom.Tokens.vertex)
        st.Set([Gf.Vec2f(*uv) for uv in uvs])
    bind(m, mat)
    return m


def box(stage: Usd.Stage, path: str, center, size, mat: UsdShade.Material,
        inward: bool = False, faces: tuple[str, ...] = tuple(FACES)) -> UsdGeom.Mesh:
    """Axis-aligned box (stage units) with uniform normals and faceVarying ``st`` in stage units
    (each face projected on its plane); ``inward`` flips it to be seen from inside."""
    points = [tuple(c + s / 2 * k for c, s, k in zip(center, size, corner)) for corner in CORNERS]
    polys = [FACES[f][0][::-1] if inward else FACES[f][0] for f in faces]
    m = mesh(stage, path, points, polys, mat)
    sign = -1.0 if inward else 1.0
    m.CreateNormalsAttr([Gf.Vec3f(*(sign * n for n in FACES[f][1])) for f in faces])
    m.SetNormalsInterpolation(UsdGeom.Tokens.uniform)
    st = []
    for f, poly in zip(faces, polys):
        axis = int(np.argmax(np.abs(FACES[f][1])))
        u, v = [a for a in range(3) if a != axis]
        st += [Gf.Vec2f(points[i][u], points[i][v]) for i in poly]
    primvar = UsdGeom.PrimvarsAPI(m).CreatePrimvar("st", Sdf.ValueTypeNames.TexCoord2fArray,
                                                   UsdGeom.Tokens.faceVarying)
    primvar.Set(st)
    return m


def closed_room(stage: Usd.Stage, half_x: float, half_z: float, height: float, floor: UsdShade.Material,
                walls: UsdShade.Material, ceiling: UsdShade.Material) -> None:
    """/World/Room: an inward-facing box on y = 0, x in [-half_x, half_x], z in [-half_z, half_z]
    (stage units), as three meshes Floor, Walls, Ceiling with their own materials."""
    xform(stage, "/World/Room")
    center, size = (0.0, height / 2, 0.0), (2 * half_x, height, 2 * half_z)
    for name, mat, faces in (("Floor", floor, ("-y",)), ("Walls", walls, ("-x", "+x", "-z", "+z")),
                             ("Ceiling", ceiling, ("+y",))):
        box(stage, f"/World/Room/{name}", center, size, mat, inward=True, faces=faces)


def xform(stage: Usd.Stage, path: str, translate=(0.0, 0.0, 0.0), rotate_y: float = 0.0,
          rotate_z: float = 0.0) -> UsdGeom.Xform:
    xf = UsdGeom.Xform.Define(stage, path)
    xf.AddTranslateOp().Set(Gf.Vec3d(*translate))
    if rotate_y:
        xf.AddRotateYOp().Set(rotate_y)
    if rotate_z:
        xf.AddRotateZOp().Set(rotate_z)
    return xf


def gprim(stage: Usd.Stage, kind, path: str, mat: UsdShade.Material, translate=(0.0, 0.0, 0.0),
          **attrs):
    """A UsdGeom gprim (``kind`` e.g. UsdGeom.Sphere) with attributes set by name."""
    g = kind.Define(stage, path)
    for name, value in attrs.items():
        g.GetPrim().GetAttribute(name).Set(value)
    if any(translate):
        g.AddTranslateOp().Set(Gf.Vec3d(*translate))
    bind(g, mat)
    return g


def camera(stage: Usd.Stage, path: str, eye, target, up=(0.0, 1.0, 0.0), focal: float = 24.0,
           aperture=(36.0, 24.0)) -> UsdGeom.Camera:
    cam = UsdGeom.Camera.Define(stage, path)
    view = Gf.Matrix4d().SetLookAt(Gf.Vec3d(*eye), Gf.Vec3d(*target), Gf.Vec3d(*up))
    cam.AddTransformOp().Set(view.GetInverse())
    cam.CreateFocalLengthAttr(focal)
    cam.CreateHorizontalApertureAttr(aperture[0])
    cam.CreateVerticalApertureAttr(aperture[1])
    return cam


def sky_and_sun(stage: Usd.Stage, directory: Path, sky: dict, sun: tuple[float, float, float], irradiance: float,
                color: tuple[float, float, float], distance: float, up=(0.0, 1.0, 0.0)) -> None:
    """A lat-long dome light at /World/Sky textured with ``procedural.sky(**sky)`` (64 px high,
    an EXR beside the scene) and a normalised distant light at /World/Sun of ``irradiance`` and
    linear ``color``, shining from direction ``sun`` (placed ``distance`` stage units away, its
    frame's up ``up``)."""
    dome = UsdLux.DomeLight_1.Define(stage, "/World/Sky")
    dome.CreateTextureFileAttr(write_exr(directory, "sky", procedural.sky(**sky, height=64)))
    dome.CreateTextureFormatAttr("latlong")
    dome.CreatePoleAxisAttr("scene")
    light = UsdLux.DistantLight.Define(stage, "/World/Sun")
    far = Gf.Vec3d(*(distance * c / math.sqrt(sum(v * v for v in sun)) for c in sun))
    light.AddTransformOp().Set(Gf.Matrix4d().SetLookAt(far, Gf.Vec3d(0, 0, 0), Gf.Vec3d(*up)).GetInverse())
    light.CreateIntensityAttr(irradiance)
    light.CreateNormalizeAttr(True)
    light.CreateColorAttr(Gf.Vec3f(*color))
