"""MaterialX documents (``.mtlx``, read with the ``materialx`` package) -> in-memory USD layers
laid out as usdMtlx lays them out (``/MaterialX/Materials/<material>``), so that USD references
to a document's materials compose although usd-core has no MaterialX file-format plugin.

Each material becomes a UsdShade Material whose ``outputs:mtlx:surface`` reads its surface
shader; every node upstream of the shader (top-level nodes and node-graph nodes, interface
inputs resolved) is authored as a Shader child of the material with ``info:id`` the node's
nodedef name (``ND_standard_surface_surfaceshader``, ``ND_image_color3``, ...), so a referenced
material carries its whole network. File inputs are authored as absolute paths with their
colour space. Converting the networks to a BSDF is ``usd_material``'s job."""
from __future__ import annotations

import re
from collections.abc import Callable
from functools import lru_cache
from pathlib import Path

from pxr import Gf, Sdf, Usd, UsdShade

from pipeline.scenes.errors import SceneError

ROOT = "/MaterialX/Materials"
_SDF_TYPES = {
    "float": Sdf.ValueTypeNames.Float, "integer": Sdf.ValueTypeNames.Int, "boolean": Sdf.ValueTypeNames.Bool,
    "color3": Sdf.ValueTypeNames.Color3f, "color4": Sdf.ValueTypeNames.Color4f,
    "vector2": Sdf.ValueTypeNames.Float2, "vector3": Sdf.ValueTypeNames.Float3,
    "vector4": Sdf.ValueTypeNames.Float4, "string": Sdf.ValueTypeNames.String,
    "filename": Sdf.ValueTypeNames.Asset, "matrix33": Sdf.ValueTypeNames.Matrix3d,
    "matrix44": Sdf.ValueTypeNames.Matrix4d}
_GF = {"color3": Gf.Vec3f, "color4": Gf.Vec4f, "vector2": Gf.Vec2f, "vector3": Gf.Vec3f, "vector4": Gf.Vec4f}


class MaterialXError(ValueError):
    """A ``.mtlx`` document that cannot be read."""


@lru_cache(maxsize=1)
def _standard_library():
    import MaterialX as mx

    library = mx.createDocument()
    mx.loadLibraries(mx.getDefaultDataLibraryFolders(), mx.getDefaultDataSearchPath(), library)
    return library


def _name(text: str) -> str:
    return re.sub(r"[^A-Za-z0-9_]", "_", text) or "_"


def _value(mx_input, folder: Path):
    """The Sdf value of a MaterialX input (file names made absolute)."""
    kind = mx_input.getType()
    if kind == "filename":
        text = mx_input.getResolvedValueString()
        return Sdf.AssetPath(str(folder / text) if text and not Path(text).is_absolute() else text)
    value = mx_input.getValue()
    if kind in _GF:
        return _GF[kind](*value.asTuple())
    if kind in ("matrix33", "matrix44"):
        rows = value.asTuple() if hasattr(value, "asTuple") else value
        return (Gf.Matrix3d if kind == "matrix33" else Gf.Matrix4d)(*rows)
    return value


class _Writer:
    """Authors one material's network into ``stage`` under ``path``."""

    def __init__(self, stage: Usd.Stage, path: str, folder: Path):
        self.stage, self.path, self.folder = stage, path, folder
        self.shaders: dict[str, UsdShade.Shader] = {}

    def node(self, node, prefix: str = "") -> UsdShade.Shader:
        """The Shader authored for MaterialX ``node`` (once), with its inputs."""
        key = f"{prefix}{node.getName()}"
        if key in self.shaders:
            return self.shaders[key]
        shader = UsdShade.Shader.Define(self.stage, f"{self.path}/{_name(key)}")
        self.shaders[key] = shader
        nodedef = node.getNodeDef()
        shader.CreateIdAttr(nodedef.getName() if nodedef else f"ND_{node.getCategory()}_{node.getType()}")
        graph = node.getParent() if prefix else None
        for mx_input in node.getInputs():
            self.input(shader, mx_input, graph, prefix)
        return shader

    def input(self, shader: UsdShade.Shader, mx_input, graph, prefix: str) -> None:
        kind = mx_input.getType()
        usd_input = shader.CreateInput(_name(mx_input.getName()), _SDF_TYPES.get(kind, Sdf.ValueTypeNames.Token))
        if graph is not None and mx_input.hasInterfaceName():
            outer = graph.getInput(mx_input.getInterfaceName())
            if outer is not None:
                mx_input = outer
                graph, prefix = None, ""
        upstream = self.upstream(mx_input, graph, prefix)
        if upstream is not None:
            source, output = upstream
            usd_input.ConnectToSource(source.ConnectableAPI(), output)
        elif mx_input.hasValueString():
            usd_input.Set(_value(mx_input, self.folder))
            space = mx_input.getActiveColorSpace()
            if kind == "filename" and space:
                usd_input.GetAttr().SetColorSpace(space)

    def upstream(self, mx_input, graph, prefix: str):
        """(Shader, output name) that ``mx_input`` is connected to, or None."""
        output_name = mx_input.getOutputString() or "out"
        if mx_input.hasNodeGraphString():
            doc_graph = mx_input.getDocument().getNodeGraph(mx_input.getNodeGraphString())
            output = doc_graph.getOutput(output_name) if doc_graph else None
            if output is None or output.getConnectedNode() is None:
                return None
            inner = output.getOutputString() or "out"
            return self.node(output.getConnectedNode(), f"{doc_graph.getName()}_"), inner
        node = mx_input.getConnectedNode()
        if node is None:
            return None
        return self.node(node, prefix), output_name


def mtlx_layer(path: str, read_include: Callable | None = None) -> Sdf.Layer:
    """An anonymous USD layer holding the materials of the MaterialX document at ``path``, its
    includes read by ``read_include`` (a MaterialX ``readXIncludeFunction``; default:
    MaterialX's own); MaterialXError when the document cannot be read (a SceneError the hook
    raises passes through)."""
    import MaterialX as mx

    doc = mx.createDocument()
    options = mx.XmlReadOptions()
    if read_include is not None:
        options.readXIncludeFunction = read_include
    try:
        mx.readFromXmlFile(doc, path, mx.FileSearchPath(), options)
    except SceneError:
        raise
    except Exception as exc:  # MaterialX raises its own ExceptionParseError / ExceptionFileMissing
        raise MaterialXError(f"{path}: not a readable MaterialX document ({exc})") from None
    doc.setDataLibrary(_standard_library())
    layer = Sdf.Layer.CreateAnonymous(f"{Path(path).name}.usda")
    stage = Usd.Stage.Open(layer)
    stage.DefinePrim("/MaterialX")
    stage.DefinePrim(ROOT)
    stage.SetDefaultPrim(stage.GetPrimAtPath("/MaterialX"))
    for material_node in doc.getMaterialNodes():
        material_path = f"{ROOT}/{_name(material_node.getName())}"
        material = UsdShade.Material.Define(stage, material_path)
        writer = _Writer(stage, material_path, Path(path).parent)
        surface = material_node.getInput("surfaceshader")
        shader_node = surface.getConnectedNode() if surface is not None else None
        if shader_node is not None:
            shader = writer.node(shader_node)
            material.CreateSurfaceOutput("mtlx").ConnectToSource(shader.ConnectableAPI(), "out")
    return layer


@lru_cache(maxsize=64)
def nodedef_defaults(node_id: str) -> dict[str, str]:
    """Input name -> default value string of a standard-library nodedef ({} when unknown)."""
    nodedef = _standard_library().getNodeDef(node_id)
    if nodedef is None:
        return {}
    return {i.getName(): i.getValueString() for i in nodedef.getActiveInputs()}
