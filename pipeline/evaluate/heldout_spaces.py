"""Which scenes the evaluation holds out, from the config alone (no store, scene or renderer).

A scene the dataset has only test items of (no training, no validation items) is held out: its
test items are the held-out items. Beyond those, ``EvaluationConfig.held_out_spaces`` when set
(each must exist and show a scene the dataset neither trains nor validates on); by default, when
the dataset holds no such scene, ``perturbations/reading_room.yaml`` (the built-in scene made for
this: a dim interior lit through a window) when it ships and the dataset does not use it, else
the shipped space (``configs/perturbations/NAME.yaml``, NAME the scene) of another scene than
the dataset's, else the dataset's first space with every material slot made metal (an
appearance never seen in training).
"""
from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from schemas.io import SpecError, load
from schemas.run import DatasetConfig, EvaluationConfig
from schemas.spec import MaterialSlot, MetalFamily, PerturbationSpace

#: The shipped configs; relative space paths that are not found beside the config resolve here.
CONFIGS_DIR = Path(__file__).resolve().parents[2] / "configs"
#: The held-out scene's space by default (relative to ``CONFIGS_DIR``).
DEFAULT_SPACE = "perturbations/reading_room.yaml"


@dataclass(frozen=True)
class HeldOutSpace:
    space: PerturbationSpace
    description: str


def resolve_path(path: str, base_dir: Path | None = None) -> tuple[Path | None, list[Path]]:
    """``path`` as found: absolute as given; relative against ``base_dir`` (default: the working
    directory), then ``CONFIGS_DIR``. Returns (the existing file or None, the directories tried)."""
    p = Path(path)
    if p.is_absolute():
        return (p if p.is_file() else None), [p.parent]
    tried = [(base_dir or Path.cwd()).resolve(), CONFIGS_DIR]
    return next((d / p for d in tried if (d / p).is_file()), None), tried


def _load(path: Path, field: str) -> PerturbationSpace:
    try:
        return load(path, PerturbationSpace)
    except SpecError as exc:
        raise SpecError(f"{field}: {exc}") from None


def seen_scenes(dataset: DatasetConfig) -> set[str]:
    """Scenes the dataset trains or validates on (a scene with only test items is held out)."""
    return {e.space.scene for e in dataset.spaces if e.train_count + e.validation_count > 0}


def held_out_spaces(cfg: EvaluationConfig, dataset: DatasetConfig, base_dir: Path | None = None
                    ) -> list[HeldOutSpace]:
    """The spaces to render held-out items of, beyond the dataset's own (module doc); ``base_dir``:
    where the config file is. None by default when the dataset already has a scene with only test
    items (those are the held-out items). A configured space that is missing, invalid or of a
    scene the dataset trains or validates on is a ``SpecError`` naming the field."""
    firsts = [e.space for e in dataset.spaces]
    if not all(isinstance(s, PerturbationSpace) for s in firsts):
        raise TypeError("dataset.spaces must be loaded (schemas.io.load resolves space paths)")
    scenes, seen = {s.scene for s in firsts}, seen_scenes(dataset)
    if cfg.held_out_spaces is not None:
        out = []
        for n, path in enumerate(cfg.held_out_spaces):
            field = f"evaluation.held_out_spaces.{n}"
            found, tried = resolve_path(path, base_dir)
            if found is None:
                raise SpecError(f"{field}: {path!r} not found (looked in {', '.join(map(str, tried))})")
            space = _load(found, field)
            if space.scene in seen:
                raise SpecError(f"{field}: the dataset trains or validates on scene {space.scene!r}, so it is not "
                                f"held out; pick a scene other than {', '.join(sorted(seen))}")
            if space.scene in scenes:
                raise SpecError(f"{field}: scene {space.scene!r} is in the dataset with test items only, which are "
                                "held-out items already; remove it here")
            out.append(HeldOutSpace(space, f"scene {space.scene} from {found}"))
        return out
    if scenes - seen:
        return []
    default = CONFIGS_DIR / DEFAULT_SPACE
    shipped = [default, *sorted(p for p in default.parent.glob("*.yaml") if p != default)]
    for path in shipped:
        if path.stem not in scenes and path.is_file():
            return [HeldOutSpace(_load(path, "evaluation.held_out_spaces"), f"built-in scene {path.stem} ({path})")]
    first = firsts[0]
    metal = {slot: MaterialSlot(choices=[MetalFamily()]) for slot in first.materials}
    space = first.model_copy(update={"materials": metal, "seed": first.seed + 1})
    return [HeldOutSpace(space, f"{first.scene} with every material metal (every built-in scene is in the dataset)")]
