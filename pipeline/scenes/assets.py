"""Confinement of a scene to a root directory: the scene file, every layer it composes
(sublayers, references, payloads) and every asset-valued attribute must resolve inside it."""
from __future__ import annotations

from pathlib import Path

from pxr import Sdf, Usd

from pipeline.scenes.errors import SceneError


def check_inside(path: str | Path, root: Path, what: str) -> Path:
    """``path`` with symlinks resolved; SceneError when it lies outside ``root``."""
    resolved = Path(path).resolve()
    if not resolved.is_relative_to(root.resolve()):
        raise SceneError(f"{what} {path} (resolves to {resolved}) is outside the scene root "
                         f"{root.resolve()}; only files under the root may be read")
    return resolved


def check_layer_tree(path: Path, root: Path) -> None:
    """Walk the composition dependencies of the layer at ``path`` before the stage is opened, so
    that no layer outside ``root`` is ever read."""
    seen: set[str] = set()
    pending = [str(check_inside(path, root, "scene"))]
    while pending:
        current = pending.pop()
        if current in seen:
            continue
        seen.add(current)
        try:
            layer = Sdf.Layer.FindOrOpen(current)
        except Exception as exc:  # pxr raises Tf.ErrorException with the parser's message
            raise SceneError(f"cannot open USD stage {current}: {exc}") from exc
        if layer is None:
            continue  # missing layers are reported by Usd.Stage.Open
        for dep in layer.GetCompositionAssetDependencies():
            if not dep:  # internal reference or payload: no other layer
                continue
            absolute = layer.ComputeAbsolutePath(dep)
            check_inside(absolute, root, f"layer {dep!r} referenced from {current}:")
            pending.append(absolute)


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
