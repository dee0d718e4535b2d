"""Opening a USD stage: root confinement, variant selections (authored in the session layer) and
the time code that time samples are read at."""
from __future__ import annotations

from pathlib import Path

from pxr import Usd

from pipeline.scenes.assets import check_layer_tree, check_stage_assets
from pipeline.scenes.errors import SceneError
from schemas.spec import StageOptions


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


def open_stage(path: Path, root: Path, options: StageOptions | None = None) -> Usd.Stage:
    """Open a USD file with every payload loaded and ``options``' variant selections applied;
    SceneError for a layer or asset outside ``root`` (checked before the stage is opened, and
    again after composition)."""
    options = options or StageOptions()
    check_layer_tree(path, root)
    if not path.is_file():
        raise SceneError(f"scene file {path} does not exist")
    try:
        stage = Usd.Stage.Open(str(path), Usd.Stage.LoadAll)
    except Exception as exc:  # pxr raises Tf.ErrorException with the parser's message
        raise SceneError(f"cannot open USD stage {path}: {exc}") from exc
    if stage is None:
        raise SceneError(f"cannot open USD stage {path}")
    if options.variants:
        select_variants(stage, options.variants)
    check_stage_assets(stage, root, stage_time(stage, options.time_code))
    return stage
