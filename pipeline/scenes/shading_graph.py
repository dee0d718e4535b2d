"""Evaluation of UsdShade node networks (UsdPreviewSurface nodes and MaterialX standard-library
nodes, authored inline or converted from ``.mtlx`` documents by ``mtlx``) into what a principled
slot can hold: a constant, one texture lookup with a per-channel affine map
(``TextureRef.scale * texel + bias``), or a per-vertex primvar colour.

Nodes: UsdUVTexture, UsdPrimvarReader_*, UsdTransform2d; MaterialX image, tiledimage,
texcoord, geompropvalue, constant, dot, convert, extract, multiply, add, subtract, mix, clamp,
normalmap and the ND_Usd* counterparts of the UsdPreviewSurface nodes. What cannot be kept exact
(an unknown node, a product of two textures, a clamp of a texture) is approximated, with a
warning naming the node and what was used instead; nothing here is fatal."""
from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np
from pxr import Sdf, Usd, UsdShade

from pipeline.scenes.converted import PrimvarColor, TextureRef

Value = np.ndarray | TextureRef | PrimvarColor
_LETTERS = "rgba"
#: Output names of texture nodes -> channel letters read.
_TEXTURE_OUTPUTS = {"rgb": "rgb", "r": "r", "g": "g", "b": "b", "a": "a", "rgba": "rgba", "out": None}
_CATEGORIES = ("UsdUVTexture", "UsdPrimvarReader", "UsdTransform2d", "tiledimage", "image", "texcoord",
               "geompropvalue", "constant", "dot", "convert", "extract", "multiply", "add", "subtract",
               "mix", "clamp", "normalmap")
#: MaterialX colour spaces -> UsdUVTexture sourceColorSpace.
_COLOR_SPACES = {"srgb_texture": "sRGB", "sRGB": "sRGB", "lin_rec709": "raw", "raw": "raw", "linear": "raw"}


def category(node_id: str | None) -> str | None:
    """The node kind of a shader id: 'image' for ND_image_color3, 'UsdUVTexture' for
    UsdUVTexture or ND_UsdUVTexture_23, ...; None when not one of the handled kinds."""
    if not node_id:
        return None
    name = node_id[3:] if node_id.startswith("ND_") else node_id
    return next((c for c in _CATEGORIES if name == c or name.startswith(c + "_")), None)


def producer(shader: UsdShade.Shader, name: str):
    """The attribute that produces input ``name`` (following node-graph interface connections):
    an input with a value, a shader output, or None when the input is not authored."""
    inp = shader.GetInput(name)
    if not inp:
        return None
    attrs = inp.GetValueProducingAttributes()
    return attrs[0] if attrs else None


def is_output(attr) -> bool:
    return UsdShade.Utils.GetType(attr.GetName()) == UsdShade.AttributeType.Output


def _width(value: Value) -> int:
    if isinstance(value, TextureRef):
        return len(value.channels)
    if isinstance(value, PrimvarColor):
        return 3
    return len(value)


def _resize(value: Value, width: int) -> Value:
    """A value with ``width`` components: a single one broadcast, extra ones dropped."""
    if _width(value) == width:
        return value
    if isinstance(value, PrimvarColor):
        return np.asarray(value.fallback, float)[:width] if width < 3 else value
    if isinstance(value, TextureRef):
        pick = [0] * width if len(value.channels) == 1 else list(range(min(width, len(value.channels))))
        pick += [pick[-1]] * (width - len(pick))
        return replace(value, channels="".join(value.channels[i] for i in pick),
                       scale=tuple(value.scale[i] for i in pick), bias=tuple(value.bias[i] for i in pick))
    return np.resize(value, width) if len(value) == 1 else np.concatenate([value, np.full(width, value[-1])])[:width]


def affine(value: Value, scale: np.ndarray, bias: np.ndarray) -> Value:
    """``scale * value + bias`` (constants (W,), broadcast to the value's width)."""
    if isinstance(value, TextureRef):
        w = len(value.channels)
        scale, bias = np.resize(scale, w), np.resize(bias, w)
        return replace(value, scale=tuple(float(v) for v in np.asarray(value.scale) * scale),
                       bias=tuple(float(v) for v in np.asarray(value.bias) * scale + bias))
    if isinstance(value, PrimvarColor):
        return replace(value, scale=tuple(float(v) for v in np.asarray(value.scale) * np.resize(scale, 3)))
    return value * scale + bias


def mean_of(value: Value) -> np.ndarray:
    """A constant standing in for ``value`` where a non-constant cannot be kept."""
    if isinstance(value, TextureRef):
        return np.asarray(value.scale) * 0.5 + np.asarray(value.bias)
    if isinstance(value, PrimvarColor):
        return np.asarray(value.fallback) * np.asarray(value.scale)
    return value


@dataclass(frozen=True)
class UV:
    """Where a texture's coordinates come from: the primvar (None: the mesh's default UV set)
    and a 3x3 affine map applied to Mitsuba UVs."""

    name: str | None
    matrix: np.ndarray


_FLIP = np.array([[1.0, 0.0, 0.0], [0.0, -1.0, 1.0], [0.0, 0.0, 1.0]])  # (s, t) <-> (u, 1 - t)


def _usd_uv_matrix(scale, rotation_deg: float, translation) -> np.ndarray:
    """A USD st transform (scale, then rotation, then translation) as a Mitsuba-UV map."""
    c, s = math.cos(math.radians(rotation_deg)), math.sin(math.radians(rotation_deg))
    usd = np.array([[c * scale[0], -s * scale[1], translation[0]],
                    [s * scale[0], c * scale[1], translation[1]], [0.0, 0.0, 1.0]])
    return _FLIP @ usd @ _FLIP


class ShadingGraph:
    """Evaluates inputs of one material's shaders at ``time``; warnings are prefixed with
    ``label``; ``max_texture_size`` is stamped on every texture found. ``uv_name`` is the first
    UV primvar a texture reads, ``color_name`` the first primvar read as a colour."""

    def __init__(self, label: str, time: Usd.TimeCode, warnings: list[str], max_texture_size: int):
        self.label, self.time, self.warnings, self.max_size = label, time, warnings, max_texture_size
        self.uv_name: str | None = None

    def warn(self, message: str) -> None:
        self.warnings.append(f"{self.label}: {message}")

    def constant(self, shader: UsdShade.Shader, name: str, default) -> np.ndarray:
        """A constant input (a connection is evaluated and averaged, with a warning)."""
        value = self.input(shader, name, default)
        if isinstance(value, np.ndarray):
            return value
        self.warn(f"input {name} of {shader.GetPath()} varies over the surface; its average is used")
        return mean_of(value)

    def input(self, shader: UsdShade.Shader, name: str, default) -> Value:
        """Input ``name`` of ``shader``: ``default`` (float or tuple) when not authored."""
        fallback = np.atleast_1d(np.asarray(default, dtype=float))
        attr = producer(shader, name)
        if attr is None:
            return fallback
        if not is_output(attr):
            value = attr.Get(self.time)
            if value is None:
                return fallback
            if isinstance(value, Sdf.AssetPath | str):
                return fallback
            return _resize(np.atleast_1d(np.asarray(value, dtype=float)).ravel(), len(fallback))
        return _resize(self.output(attr, fallback), len(fallback))

    def output(self, attr, fallback: np.ndarray) -> Value:
        """The value of a shader output ``attr`` (its node evaluated)."""
        node = UsdShade.Shader(attr.GetPrim())
        out_name = UsdShade.Utils.GetBaseNameAndType(attr.GetName())[0]
        node_id = node.GetIdAttr().Get()
        kind = category(node_id)
        if kind in ("UsdUVTexture", "image", "tiledimage"):
            return self.texture(node, kind, out_name, fallback)
        if kind in ("UsdPrimvarReader", "geompropvalue"):
            return self.primvar(node, kind, fallback)
        if kind in ("constant", "dot", "convert", "normalmap"):
            return self.input(node, "value" if kind == "constant" else "in", fallback)
        if kind == "extract":
            value = self.input(node, "in", (0.0, 0.0, 0.0, 0.0))
            index = int(self.constant(node, "index", 0.0)[0])
            return _resize(self._channel(value, index), 1)
        if kind in ("multiply", "add", "subtract", "mix", "clamp"):
            return self.math(node, kind, fallback)
        self.warn(f"node {node.GetPath()} ({node_id}) is not supported; the input's fallback "
                  f"{fallback.tolist()} is used")
        return fallback

    def _channel(self, value: Value, index: int) -> Value:
        if isinstance(value, TextureRef):
            index = min(index, len(value.channels) - 1)
            return replace(value, channels=value.channels[index], scale=(value.scale[index],),
                           bias=(value.bias[index],))
        return np.atleast_1d(mean_of(value)[min(index, _width(value) - 1)])

    def math(self, node: UsdShade.Shader, kind: str, fallback: np.ndarray) -> Value:
        w = len(fallback)
        zero, one = np.zeros(w), np.ones(w)
        if kind == "clamp":
            value = self.input(node, "in", fallback)
            low, high = self.constant(node, "low", zero), self.constant(node, "high", one)
            if isinstance(value, np.ndarray):
                return np.clip(value, low, high)
            if np.any(low > 0.0) or np.any(high < 1.0):
                self.warn(f"clamp {node.GetPath()} of a texture ignored")
            return value
        if kind == "mix":
            fg, bg = self.input(node, "fg", fallback), self.input(node, "bg", fallback)
            mix = self.input(node, "mix", 0.0)
            if not isinstance(mix, np.ndarray):
                self.warn(f"mix {node.GetPath()}: a varying mix amount is taken at its average")
                mix = mean_of(mix)
            a, b = (fg, bg) if not isinstance(fg, np.ndarray) else (bg, fg)
            amount = mix if a is fg else 1.0 - mix  # weight of a
            if not isinstance(b, np.ndarray):
                self.warn(f"mix {node.GetPath()} of two varying inputs: the second is averaged")
                b = mean_of(b)
            return affine(a, np.resize(amount, w), np.resize(1.0 - amount, w) * np.resize(b, w))
        in1 = self.input(node, "in1", fallback)
        in2 = self.input(node, "in2", zero if kind in ("add", "subtract") else one)
        if isinstance(in1, np.ndarray) and isinstance(in2, np.ndarray):
            return {"multiply": in1 * in2, "add": in1 + in2, "subtract": in1 - in2}[kind]
        if not isinstance(in1, np.ndarray) and not isinstance(in2, np.ndarray):
            self.warn(f"{kind} {node.GetPath()} of two varying inputs: the second is averaged")
            in2 = mean_of(in2)
        if kind == "multiply":
            value, c = (in1, in2) if isinstance(in2, np.ndarray) else (in2, in1)
            return affine(value, c, zero)
        if kind == "add":
            value, c = (in1, in2) if isinstance(in2, np.ndarray) else (in2, in1)
            return affine(value, one, c)
        if isinstance(in2, np.ndarray):  # texture - c
            return affine(in1, one, -in2)
        return affine(in2, -one, in1)  # c - texture

    def primvar(self, node: UsdShade.Shader, kind: str, fallback: np.ndarray) -> Value:
        name = str(self._plain(node, "varname" if kind == "UsdPrimvarReader" else "geomprop", "") or "")
        default = self.input(node, "fallback" if kind == "UsdPrimvarReader" else "default", fallback)
        default = mean_of(default)
        if len(fallback) == 3 and name:
            return PrimvarColor(name=name, fallback=tuple(float(np.clip(v, 0.0, 1.0)) for v in _resize(default, 3)))
        self.warn(f"primvar {name!r} read by {node.GetPath()} is used as its fallback {default.tolist()} "
                  "(only colour primvars are read per vertex)")
        return default

    def _plain(self, node: UsdShade.Shader, name: str, default):
        attr = producer(node, name)
        value = attr.Get(self.time) if attr is not None and not is_output(attr) else None
        return default if value is None else value

    def texture(self, node: UsdShade.Shader, kind: str, out_name: str, fallback: np.ndarray) -> Value:
        file_attr = producer(node, "file")
        asset = file_attr.Get(self.time) if file_attr is not None and not is_output(file_attr) else None
        default = mean_of(self.input(node, "fallback" if kind == "UsdUVTexture" else "default", fallback))
        if not isinstance(asset, Sdf.AssetPath) or not asset.path:
            self.warn(f"texture {node.GetPath()} has no file; fallback used")
            return default
        if "<UDIM>" in asset.path:
            self.warn(f"UDIM texture {asset.path} is not supported; fallback used")
            return default
        if not asset.resolvedPath:
            self.warn(f"texture file {asset.path!r} of {node.GetPath()} not found; fallback used")
            return default
        letters = _TEXTURE_OUTPUTS.get(out_name, "rgb")
        if letters is None:  # MaterialX image: the node type says how many channels
            letters = {"float": "r", "color4": "rgba", "vector4": "rgba", "vector2": "rg"}.get(
                str(node.GetIdAttr().Get()).rsplit("_", 1)[-1], "rgb")
        if kind == "UsdUVTexture":
            space = str(self._plain(node, "sourceColorSpace", "auto"))
            scale = np.asarray(self._plain(node, "scale", (1.0, 1.0, 1.0, 1.0)), dtype=float)
            bias = np.asarray(self._plain(node, "bias", (0.0, 0.0, 0.0, 0.0)), dtype=float)
            wrap = str(self._plain(node, "wrapS", "useMetadata"))
            if wrap not in ("repeat", "useMetadata"):
                self.warn(f"texture {node.GetPath()} wrapS {wrap} rendered as repeat")
            uv = self.uv(node, "st")
        else:
            space = _COLOR_SPACES.get(file_attr.GetColorSpace() if file_attr.HasColorSpace() else "", "raw")
            scale, bias = np.ones(4), np.zeros(4)
            uv = self.uv(node, "texcoord")
            if kind == "tiledimage":
                tiling = self.constant(node, "uvtiling", (1.0, 1.0))
                offset = self.constant(node, "uvoffset", (0.0, 0.0))
                uv = UV(uv.name, _usd_uv_matrix(tiling, 0.0, -offset) @ uv.matrix)
        if uv.name is not None and self.uv_name is None:
            self.uv_name = uv.name
        idx = [_LETTERS.index(c) for c in letters]
        return TextureRef(path=asset.resolvedPath, channels=letters, color_space=space,
                          scale=tuple(float(scale[i]) for i in idx), bias=tuple(float(bias[i]) for i in idx),
                          uv_transform=tuple(float(v) for v in uv.matrix.ravel()), max_size=self.max_size)

    def uv(self, node: UsdShade.Shader, name: str) -> UV:
        """Follow a texture's coordinate input through UsdTransform2d to a primvar reader."""
        attr = producer(node, name)
        if attr is None or not is_output(attr):
            return UV(None, np.eye(3))
        source = UsdShade.Shader(attr.GetPrim())
        kind = category(source.GetIdAttr().Get())
        if kind == "UsdTransform2d":
            matrix = _usd_uv_matrix(self.constant(source, "scale", (1.0, 1.0)),
                                    float(self.constant(source, "rotation", 0.0)[0]),
                                    self.constant(source, "translation", (0.0, 0.0)))
            inner = self.uv(source, "in")
            return UV(inner.name, matrix @ inner.matrix)
        if kind == "UsdPrimvarReader":
            return UV(str(self._plain(source, "varname", "st")), np.eye(3))
        if kind == "geompropvalue":
            return UV(str(self._plain(source, "geomprop", "st")), np.eye(3))
        if kind != "texcoord":
            self.warn(f"texture coordinates from {source.GetPath()} ({source.GetIdAttr().Get()}) are not "
                      "supported; the mesh's UVs are used")
        return UV(None, np.eye(3))
