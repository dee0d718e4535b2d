"""Confinement of a scene to a root directory: the scene file, every layer it composes
(sublayers, references, payloads) and every asset-valued attribute must resolve inside it.
Walking the layer tree before the stage is opened also finds the MaterialX documents it
references (usd-core cannot open them) and the layers that do not exist (an error once the
composed stage is seen to need them)."""
from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

from pxr import Ar, Sdf, Usd

from pipeline.scenes.errors import SceneError

MTLX_SUFFIX = ".mtlx"


def file_of(path: str | Path) -> Path:
    """The file a path names on disk: the outermost package of ``pkg.usdz[inner]``, else itself."""
    text = str(path)
    return Path(Ar.SplitPackageRelativePathOuter(text)[0] if Ar.IsPackageRelativePath(text) else text)


def check_inside(path: str | Path, root: Path, what: str) -> Path:
    """``path`` (its package file for ``pkg.usdz[inner]``) with symlinks resolved; SceneError when
    it lies outside ``root``."""
    resolved = file_of(path).resolve()
    if not resolved.is_relative_to(root.resolve()):
        raise SceneError(f"{what} {path} (resolves to {resolved}) is outside the scene root "
                         f"{root.resolve()}; only files under the root may be read (set scene_root to "
                         "a folder that holds them all)")
    return resolved


@dataclass(frozen=True)
class Dependency:
    """A layer or document ``asset`` as written in ``referrer`` (a layer identifier), and where
    it points (``path``: absolute, or anchored to the referrer's folder when it does not exist)."""

    asset: str
    referrer: str
    path: str


@dataclass
class LayerTree:
    """What the walk found: the layers opened (kept alive so that in-memory edits survive until
    the stage is opened; ``root`` is the scene file's, symlinks resolved: the stage must be
    opened through it), MaterialX documents and missing layers."""

    root: str
    layers: dict[str, Sdf.Layer] = field(default_factory=dict)
    mtlx: list[Dependency] = field(default_factory=list)
    missing: list[Dependency] = field(default_factory=list)


def _anchored(layer: Sdf.Layer, asset: str) -> str:
    absolute = layer.ComputeAbsolutePath(asset)
    if Path(absolute).is_absolute() or Ar.IsPackageRelativePath(absolute):
        return absolute
    return str(file_of(layer.realPath or layer.identifier).parent / asset)


def _exists(path: str) -> bool:
    if not file_of(path).is_file():
        return False
    return not Ar.IsPackageRelativePath(path) or bool(Ar.GetResolver().Resolve(path))


def walk_layer_tree(path: Path, root: Path) -> LayerTree:
    """Walk the composition dependencies of the layer at ``path`` before the stage is opened, so
    that no layer outside ``root`` is ever read; collect MaterialX documents and missing layers
    instead of opening them."""
    tree = LayerTree(str(check_inside(path, root, "scene")))
    pending = [tree.root]
    while pending:
        current = pending.pop()
        if current in tree.layers:
            continue
        try:
            layer = Sdf.Layer.FindOrOpen(current)
        except Exception as exc:  # pxr raises Tf.ErrorException with the parser's message
            raise SceneError(f"cannot open USD stage {current}: {exc}") from exc
        if layer is None:
            raise SceneError(f"cannot open USD stage {current}")
        tree.layers[current] = layer
        for asset in layer.GetCompositionAssetDependencies():
            if not asset or Sdf.Layer.IsAnonymousLayerIdentifier(asset):  # internal, or in memory
                continue
            dep = Dependency(asset, layer.identifier, _anchored(layer, asset))
            if not _exists(dep.path):
                tree.missing.append(dep)
                continue
            check_inside(dep.path, root, f"layer {asset!r} referenced from {layer.identifier}:")
            if file_of(dep.path).suffix.lower() == MTLX_SUFFIX:
                tree.mtlx.append(dep)
            else:
                pending.append(dep.path)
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


def check_stage_assets(stage: Usd.Stage, root: Path, time: Usd.TimeCode) -> None:
    """After opening: every used layer and every resolved asset-valued attribute lies under
    ``root`` (catches search-path resolution and asset attributes such as texture files)."""
    for layer in stage.GetUsedLayers():
        if not layer.anonymous:
            check_inside(layer.realPath, root, "layer")
    asset_types = (Sdf.ValueTypeNames.Asset, Sdf.ValueTypeNames.AssetArray)
    for prim in stage.Traverse(Usd.TraverseInstanceProxies()):
        for attr in prim.GetAttributes():
            if attr.GetTypeName() not in asset_types or not attr.HasAuthoredValue():
                continue
            value = attr.Get(time)
            for asset in (value if attr.GetTypeName() == Sdf.ValueTypeNames.AssetArray else [value]):
                if asset is not None and asset.resolvedPath:
                    check_inside(asset.resolvedPath, root, f"asset {asset.path!r} of {attr.GetPath()}:")
