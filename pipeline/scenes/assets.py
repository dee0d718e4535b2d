"""Confinement of a scene to its root, decided before USD opens anything.

The layer tree is walked from the scene file: each layer is opened only after its own path was
checked, and every asset path it holds (sublayers, references, payloads, value clips, clip
manifests and templates, asset-valued attributes and metadata: textures) is anchored as USD
anchors it (``Sdf.Layer.ComputeAbsolutePath``, what composition and attribute resolution use)
and checked against the root before anything it names is opened. USD's default resolver looks
for a bare name that is not beside its layer in the working directory and the search paths:
such a path (and a clip template written as a bare name) is refused, so every path USD can open
is one that was checked. Clip layers and manifests are walked like layers (their values hold
asset paths too); a clip template's matching files are each checked. Refused, with one message
whether or not the file exists (``reference.outside_root``): any path outside the root, a
symlink leading out of it, ``file:`` URIs outside it; other URIs and variable expressions are
refused too (they could name any file). MaterialX documents (usd-core cannot open them) are
collected for ``usd_stage``, which reads them with an include hook that checks each include
first (``mtlx_includes_inside``); layers that do not exist are collected as missing (an error
once the composed stage is seen to need them)."""
from __future__ import annotations

import os
import re
import urllib.parse
from dataclasses import dataclass, field
from pathlib import Path

from pxr import Ar, Sdf, Usd, UsdUtils

from pipeline.scenes.errors import SceneError
from pipeline.scenes.reference import is_inside, outside_root

MTLX_SUFFIX = ".mtlx"
_URI = re.compile(r"^([A-Za-z][A-Za-z0-9+.-]+):")
#: The numbered part of a clip template's file name: ``###`` (integer frames) or ``##.##``.
_TEMPLATE_DIGITS = re.compile(r"#+(?:\.#+)?")


def file_of(path: str | Path) -> Path:
    """The file a path names on disk: the outermost package of ``pkg.usdz[inner]``, else itself."""
    text = str(path)
    return Path(Ar.SplitPackageRelativePathOuter(text)[0] if Ar.IsPackageRelativePath(text) else text)


def check_inside(path: str | Path, root: Path, what: str) -> Path:
    """``path`` (its package file for ``pkg.usdz[inner]``) when it lies inside ``root`` with
    symlinks resolved; SceneError (``reference.outside_root``) otherwise."""
    if not is_inside(file_of(path), root):
        raise outside_root(what, path, root)
    return Path(path)


def pxr_message(exc: BaseException) -> str:
    """The messages of a pxr ``Tf.ErrorException`` in one line (each error's text, not where in
    USD's sources it was raised)."""
    parts = []
    for line in str(exc).splitlines():
        line = line.strip()
        if line.startswith("Error in") and " : " in line:
            line = line.split(" : ", 1)[1]
        line = line.strip().strip("'").strip()
        if line:
            parts.append(line)
    return "; ".join(parts)[:400] or type(exc).__name__


@dataclass(frozen=True)
class Dependency:
    """A layer or document ``asset`` as written in ``referrer`` (a layer identifier), and the
    absolute path it names (``path``), checked inside the root."""

    asset: str
    referrer: str
    path: str


@dataclass
class LayerTree:
    """What the walk found: the layers opened (kept alive, so that in-memory edits survive until
    the stage is opened; ``root`` is the scene file's, symlinks resolved: the stage must be
    opened through it), MaterialX documents and missing layers."""

    root: str
    layers: dict[str, Sdf.Layer] = field(default_factory=dict)
    mtlx: list[Dependency] = field(default_factory=list)
    missing: list[Dependency] = field(default_factory=list)


def _anchor(layer: Sdf.Layer, asset: str, root: Path, what: str) -> str:
    """The absolute path (or ``pkg.usdz[inner]``) that ``asset``, written in ``layer``, names,
    anchored to the layer as USD anchors it; SceneError when it lies outside ``root``, is a URI
    or a variable expression, or is a bare name that is not beside the layer."""
    where = f"{what} {asset!r} in {layer.identifier}"
    if "{" in asset or asset.startswith("`"):
        raise SceneError(f"{where} uses a variable expression, which is not read (it could name any file); write "
                         "the path out")
    scheme = _URI.match(asset)
    if scheme:  # (two letters at least: a one-letter "scheme" is a drive letter)
        if scheme.group(1).lower() == "file":
            local = urllib.parse.unquote(urllib.parse.urlparse(asset).path)
            if not is_inside(local, root):
                raise outside_root(f"{where}:", local, root)
        raise SceneError(f"{where} is a URI, which is not read; write a path relative to the layer")
    absolute = layer.ComputeAbsolutePath(asset)
    if not (Path(absolute).is_absolute() or Ar.IsPackageRelativePath(absolute)):
        raise SceneError(f"{where} is a bare name that is not beside the layer, so USD would look for it in the "
                         f"working directory and its search paths; add the file there or write ./{asset}")
    check_inside(absolute, root, f"{where}:")
    return absolute


def _clip_assets(layer: Sdf.Layer) -> tuple[set[str], set[str]]:
    """(clip layer and manifest asset paths, clip template asset paths) authored in ``layer``,
    variants included."""
    layers: set[str] = set()
    templates: set[str] = set()

    def visit(path: Sdf.Path) -> None:
        if not (path.IsPrimPath() or path.IsPrimVariantSelectionPath()):
            return
        spec = layer.GetObjectAtPath(path)
        clips = spec.GetInfo("clips") if spec is not None and spec.HasInfo("clips") else {}
        for clip_set in clips.values():
            layers.update(a.path for a in clip_set.get("assetPaths", []) if a.path)
            manifest = clip_set.get("manifestAssetPath")
            if manifest is not None and manifest.path:
                layers.add(manifest.path)
            if clip_set.get("templateAssetPath"):
                templates.add(clip_set["templateAssetPath"])

    layer.Traverse(Sdf.Path.absoluteRootPath, visit)
    return layers, templates


def _template_files(layer: Sdf.Layer, template: str, root: Path) -> list[str]:
    """The existing files the clip template ``template`` of ``layer`` (``#`` for digits) can
    expand to, each checked inside ``root``; a bare-name template is refused (each clip it
    makes could be looked for in the working directory)."""
    where = f"clip template {template!r} in {layer.identifier}"
    if not template.startswith(("/", "./", "../")):
        raise SceneError(f"{where} is a bare name: its clips could be looked for in the working directory and "
                         f"USD's search paths; write ./{template}")
    folder, name = os.path.split(_anchor(layer, template, root, "clip template"))
    pattern = re.compile(r"-?\d+(?:\.\d+)?".join(re.escape(p) for p in _TEMPLATE_DIGITS.split(name)) + r"\Z")
    if not os.path.isdir(folder):
        return []
    return [str(check_inside(os.path.join(folder, entry), root, f"{where}: its clip"))
            for entry in sorted(os.listdir(folder)) if pattern.match(entry)]


def _open_layer(path: str) -> Sdf.Layer:
    try:
        layer = Sdf.Layer.FindOrOpen(path)
    except Exception as exc:  # pxr raises Tf.ErrorException with the parser's message
        raise SceneError(f"cannot open USD stage {path}: {pxr_message(exc)}") from None
    if layer is None:
        raise SceneError(f"cannot open USD stage {path}")
    return layer


def _confine(layer: Sdf.Layer, root: Path, tree: LayerTree) -> list[str]:
    """Check every asset path of ``layer`` against ``root`` (the layer is not modified); record
    MaterialX documents and missing layers; returns the layers to walk next (composition arcs,
    clips, manifests, template matches)."""
    composed = set(layer.GetCompositionAssetDependencies())
    for asset in composed:
        if asset.startswith("`"):
            _anchor(layer, asset, root, "layer")  # refused: a variable expression
    clips, templates = _clip_assets(layer)
    assets: list[str] = []
    UsdUtils.ModifyAssetPaths(layer, lambda a: assets.append(a) or a)  # returns each unchanged: only listed
    follow: list[str] = []
    for asset in dict.fromkeys(assets):
        if not asset or Sdf.Layer.IsAnonymousLayerIdentifier(asset):  # internal, or in memory
            continue
        if asset in templates:
            follow += _template_files(layer, asset, root)
            continue
        kind = "layer" if asset in composed else "clip" if asset in clips else "asset"
        target = _anchor(layer, asset, root, kind)
        if kind == "asset":
            continue
        dep = Dependency(asset, layer.identifier, target)
        if file_of(target).suffix.lower() == MTLX_SUFFIX:
            tree.mtlx.append(dep)
        elif file_of(target).is_file() and (not Ar.IsPackageRelativePath(target) or Ar.GetResolver().Resolve(target)):
            follow.append(target)
        elif kind == "layer":
            tree.missing.append(dep)
    return follow


def walk_layer_tree(path: Path, root: Path) -> LayerTree:
    """Walk and confine (see the module doc) every layer the scene at ``path`` can load, before
    the stage is opened; SceneError for the first path outside ``root`` (nothing outside it is
    opened) or a layer that cannot be parsed."""
    check_inside(path, root, "scene")
    tree = LayerTree(str(Path(path).resolve()))
    pending = [tree.root]
    while pending:
        current = pending.pop()
        if current in tree.layers:
            continue
        layer = _open_layer(current)
        tree.layers[current] = layer
        pending += _confine(layer, root, tree)
    return tree


def check_missing(stage: Usd.Stage, tree: LayerTree) -> None:
    """SceneError for the first missing layer the composed stage needs (layers missing only
    from unselected variants are ignored); names the layer, where it was looked for and the
    layer that references it."""
    errors = [str(e) for e in stage.GetCompositionErrors()]
    for dep in tree.missing:
        if any(f"@{dep.path}@" in e or f"@{dep.asset}@" in e for e in errors):
            raise SceneError(f"missing layer {dep.asset!r} (looked for {dep.path}), referenced from "
                             f"{dep.referrer}: no such file; fix the asset path in that layer or "
                             "add the file")


def mtlx_includes_inside(root: Path):
    """A MaterialX ``readXIncludeFunction`` that reads an include only when the file it names
    (beside the including document, or where MaterialX finds it) lies inside ``root``;
    SceneError otherwise, before it is opened."""
    import MaterialX as mx

    def read_include(doc, filename, search_path, options) -> None:
        href = filename.asString()
        beside = Path(search_path.asString().split(mx.PATH_LIST_SEPARATOR)[0]) / href
        found = Path(os.path.abspath(search_path.find(filename).asString()))
        for candidate in (beside, found):
            if not is_inside(candidate, root):
                raise outside_root(f"MaterialX include {href!r}:", os.path.normpath(candidate), root)
        mx.readFromXmlFile(doc, mx.FilePath(str(found)), search_path, options)

    return read_include
