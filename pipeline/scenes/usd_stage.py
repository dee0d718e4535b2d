"""Opening a USD stage: root confinement before anything is opened (``assets``), MaterialX
documents (converted to in-memory layers that the referencing layers are pointed at, in memory
only; their includes and texture files confined too), variant selections (authored in the
session layer; the files are never modified), missing layers, and the time code that time
samples are read at."""
from __future__ import annotations

import os
from dataclasses import dataclass, field
from pathlib import Path

from pxr import Sdf, Usd, UsdUtils

from pipeline.scenes.assets import (
    LayerTree,
    check_inside,
    check_missing,
    mtlx_includes_inside,
    pxr_message,
    walk_layer_tree,
)
from pipeline.scenes.errors import SceneError
from pipeline.scenes.mtlx import MaterialXError, mtlx_layer
from schemas.spec import StageOptions

#: Converted MaterialX documents by (path, mtime, scene root): the layer (empty when unreadable)
#: and why it is unreadable (None when it was read). Kept for the process so that every layer
#: pointed at one always finds it.
_MTLX_LAYERS: dict[tuple[str, float, str], tuple[Sdf.Layer, str | None]] = {}


@dataclass
class OpenedStage:
    """A composed stage, the layer tree that was walked to open it (its layers kept alive) and
    warnings about what was read around it (unreadable MaterialX documents)."""

    stage: Usd.Stage
    tree: LayerTree
    warnings: list[str] = field(default_factory=list)


def stage_time(stage: Usd.Stage, time_code: float | None = None) -> Usd.TimeCode:
    """``time_code`` if given; else the start time code when the stage authors a time range,
    else default-or-earliest samples."""
    if time_code is not None:
        return Usd.TimeCode(time_code)
    if stage.HasAuthoredTimeCodeRange():
        return Usd.TimeCode(stage.GetStartTimeCode())
    return Usd.TimeCode.EarliestTime()


def select_variants(stage: Usd.Stage, variants: dict[str, dict[str, str]]) -> None:
    """Author variant selections in the session layer (the files are not modified); SceneError
    naming the prim, set or variant that does not exist, with the choices."""
    with Usd.EditContext(stage, stage.GetSessionLayer()):
        for path, selections in sorted(variants.items()):
            prim = stage.GetPrimAtPath(path)
            if not prim:
                raise SceneError(f"stage.variants.{path}: no such prim in the stage")
            sets = prim.GetVariantSets()
            for name, choice in sorted(selections.items()):
                if not sets.HasVariantSet(name):
                    raise SceneError(f"stage.variants.{path}.{name}: no such variant set; "
                                     f"{path} has {sets.GetNames()}")
                options = sets.GetVariantSet(name).GetVariantNames()
                if choice not in options:
                    raise SceneError(f"stage.variants.{path}.{name}: no variant {choice!r}; "
                                     f"choices are {options}")
                sets.GetVariantSet(name).SetVariantSelection(choice)


def _mtlx(path: str, root: Path) -> tuple[Sdf.Layer, str | None]:
    """The converted document at ``path``: its includes read only inside ``root`` (SceneError
    otherwise), its texture files checked inside ``root``."""
    key = (path, os.path.getmtime(path), str(root.resolve()))
    if key not in _MTLX_LAYERS:
        try:
            layer, reason = mtlx_layer(path, mtlx_includes_inside(root)), None
        except MaterialXError as exc:
            layer, reason = Sdf.Layer.CreateAnonymous(f"{Path(path).name}.unreadable.usda"), str(exc)
        textures: list[str] = []
        UsdUtils.ModifyAssetPaths(layer, lambda asset: textures.append(asset) or asset)
        for texture in textures:
            check_inside(texture, root, f"texture of MaterialX document {path}:")
        _MTLX_LAYERS[key] = (layer, reason)
    return _MTLX_LAYERS[key]


def _point_at_mtlx_layers(tree: LayerTree, root: Path) -> dict[str, str]:
    """Point every reference to a MaterialX document at its converted layer (edits of the
    referencing layers in memory, never saved). Returns unreadable layer id -> reason."""
    unreadable: dict[str, str] = {}
    by_referrer: dict[str, dict[str, str]] = {}
    for dep in tree.mtlx:
        layer, reason = _mtlx(dep.path, root)
        by_referrer.setdefault(dep.referrer, {})[dep.asset] = layer.identifier
        if reason is not None:
            unreadable[layer.identifier] = f"{reason} (referenced from {dep.referrer})"
    for layer in tree.layers.values():
        mapping = by_referrer.get(layer.identifier)
        if mapping:
            UsdUtils.ModifyAssetPaths(layer, lambda asset, mapping=mapping: mapping.get(asset, asset))
    return unreadable


def open_stage(path: Path, root: Path, options: StageOptions | None = None) -> OpenedStage:
    """Open a USD file (.usd/.usda/.usdc/.usdz) with every payload loaded and ``options``'
    variant selections applied; SceneError for a layer or asset outside ``root`` (decided before
    any of it is opened: ``assets``) and for a missing layer the composed stage needs."""
    options = options or StageOptions()
    if not path.is_file():
        raise SceneError(f"scene file {path} does not exist")
    tree = walk_layer_tree(path, root)
    unreadable = _point_at_mtlx_layers(tree, root)
    try:
        stage = Usd.Stage.Open(tree.layers[tree.root], Usd.Stage.LoadAll)
    except Exception as exc:  # pxr raises Tf.ErrorException with the parser's message
        raise SceneError(f"cannot open USD stage {path}: {pxr_message(exc)}") from None
    if stage is None:
        raise SceneError(f"cannot open USD stage {path}")
    if options.variants:
        select_variants(stage, options.variants)
    check_missing(stage, tree)
    used = {layer.identifier for layer in stage.GetUsedLayers()}
    warnings = [f"MaterialX document skipped: {reason}; its materials fall back to displayColor or grey"
                for identifier, reason in sorted(unreadable.items()) if identifier in used]
    return OpenedStage(stage, tree, warnings)
