"""Which scenes the evaluation holds out, from the config alone (no store, scene or renderer).

A scene the dataset has only test items of (no training, no validation items) is held out: its
test items are the held-out items. Beyond those, ``EvaluationConfig.held_out_spaces`` when set
(each must exist and show a scene the dataset neither trains nor validates on; a relative path is
repository-relative, as ``schemas.io.load`` leaves the files of the repository); by default, when
the dataset holds no such scene, ``configs/perturbations/reading_room.yaml`` (the built-in scene
made for this: a dim interior lit through a window) when it ships and the dataset does not use
it, else the shipped space (``configs/perturbations/NAME.yaml``, NAME the scene) of another scene
than the dataset's, else the dataset's first space with every material slot made metal (an
appearance never seen in training).
"""
from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from pipeline.paths import CONFIGS_DIR
from schemas.io import SpecError, load, repo_path
from schemas.run import DatasetConfig, EvaluationConfig
from schemas.spec import MaterialSlot, MetalFamily, PerturbationSpace

#: The held-out scene's space by default.
DEFAULT_SPACE = CONFIGS_DIR / "perturbations" / "reading_room.yaml"


@dataclass(frozen=True)
class HeldOutSpace:
    space: PerturbationSpace
    description: str


def _load(path: Path, field: str) -> PerturbationSpace:
    try:
        return load(path, PerturbationSpace)
    except SpecError as exc:
        raise SpecError(f"{field}: {exc}") from None


def seen_scenes(dataset: DatasetConfig) -> set[str]:
    """Scenes the dataset trains or validates on (a scene with only test items is held out)."""
    return {e.space.scene for e in dataset.spaces if e.train_count + e.validation_count > 0}


def configured_spaces(paths: list[str], dataset: DatasetConfig) -> list[HeldOutSpace]:
    """The spaces at ``paths`` (``EvaluationConfig.held_out_spaces``), each checked: it exists and
    shows a scene the dataset neither trains nor validates on nor already holds; else a
    ``SpecError`` naming the field."""
    scenes, seen = {e.space.scene for e in dataset.spaces}, seen_scenes(dataset)
    out = []
    for n, path in enumerate(paths):
        field = f"evaluation.held_out_spaces.{n}"
        found = repo_path(path)
        if not found.is_file():
            raise SpecError(f"{field}: {path!r} not found at {found} (a config file's relative paths resolve beside "
                            "it; paths in a config object are repository-relative)")
        space = _load(found, field)
        if space.scene in seen:
            raise SpecError(f"{field}: the dataset trains or validates on scene {space.scene!r}, so it is not "
                            f"held out; pick a scene other than {', '.join(sorted(seen))}")
        if space.scene in scenes:
            raise SpecError(f"{field}: scene {space.scene!r} is in the dataset with test items only, which are "
                            "held-out items already; remove it here")
        out.append(HeldOutSpace(space, f"scene {space.scene} from {found}"))
    return out


def default_space(dataset: DatasetConfig) -> HeldOutSpace:
    """The held-out space by default (module doc) for a dataset without a test-only scene."""
    scenes = {e.space.scene for e in dataset.spaces}
    shipped = [DEFAULT_SPACE, *sorted(p for p in DEFAULT_SPACE.parent.glob("*.yaml") if p != DEFAULT_SPACE)]
    for path in shipped:
        if path.stem not in scenes and path.is_file():
            return HeldOutSpace(_load(path, "evaluation.held_out_spaces"), f"built-in scene {path.stem} ({path})")
    first = dataset.spaces[0].space
    metal = {slot: MaterialSlot(choices=[MetalFamily()]) for slot in first.materials}
    space = first.model_copy(update={"materials": metal, "seed": first.seed + 1})
    return HeldOutSpace(space, f"{first.scene} with every material metal (every built-in scene is in the dataset)")


def held_out_spaces(cfg: EvaluationConfig, dataset: DatasetConfig) -> list[HeldOutSpace]:
    """The spaces to render held-out items of, beyond the dataset's own (module doc): none by
    default when the dataset already has a scene with only test items (those are the held-out
    items). A configured space that is missing, invalid or of a scene the dataset trains or
    validates on is a ``SpecError`` naming the field."""
    if not all(isinstance(e.space, PerturbationSpace) for e in dataset.spaces):
        raise TypeError("dataset.spaces must be loaded (schemas.io.load resolves space paths)")
    if cfg.held_out_spaces is not None:
        return configured_spaces(cfg.held_out_spaces, dataset)
    if {e.space.scene for e in dataset.spaces} - seen_scenes(dataset):
        return []
    return [default_space(dataset)]
