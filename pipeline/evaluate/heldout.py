"""Items of scenes the dataset never trains, validates or tests on, rendered by the dataset stage.

The held-out spaces are ``EvaluationConfig.held_out_spaces`` when set (each must exist and show
a scene the dataset does not have); by default ``perturbations/reading_room.yaml`` (the built-in
scene made for this: a dim interior lit through a window) when it ships and the dataset does
not use it, else the shipped space of another built-in scene than the dataset's, else the
dataset's first space with every material slot made metal (an appearance never seen in
training). Their items are ``test`` items of one cache store (the evaluated store's render
settings; keyed by them and the spaces), rendered once with ``pipeline.dataset.render_item``
and reused afterwards.
"""
from __future__ import annotations

import hashlib
import os
from dataclasses import dataclass
from pathlib import Path

from pipeline.dataset.plan import render_fingerprint, space_fingerprint
from pipeline.scenes.library import BUILTIN_SCENES
from pipeline.store import DatasetStore
from schemas.io import SpecError, load
from schemas.render import RenderSettings
from schemas.run import DatasetConfig, EvaluationConfig, SpaceItems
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


def dataset_scenes(store: DatasetStore) -> list[str]:
    """Scene names of every space of the store's dataset."""
    attrs = store.attrs
    return sorted(attrs.get("scenes") or {s["scene"] for s in attrs.get("spaces", [])})


def _load(path: Path, field: str) -> PerturbationSpace:
    try:
        return load(path, PerturbationSpace)
    except SpecError as exc:
        raise SpecError(f"{field}: {exc}") from None


def held_out_spaces(cfg: EvaluationConfig, store: DatasetStore, base_dir: Path | None = None) -> list[HeldOutSpace]:
    """The held-out spaces for ``store`` (module doc); ``base_dir``: where the config file is.
    A configured space that is missing, invalid or of a scene the dataset has is a ``SpecError``
    naming the field."""
    scenes = set(dataset_scenes(store))
    if cfg.held_out_spaces is not None:
        out = []
        for n, path in enumerate(cfg.held_out_spaces):
            field = f"evaluation.held_out_spaces.{n}"
            found, tried = resolve_path(path, base_dir)
            if found is None:
                raise SpecError(f"{field}: {path!r} not found (looked in {', '.join(map(str, tried))})")
            space = _load(found, field)
            if space.scene in scenes:
                raise SpecError(f"{field}: scene {space.scene!r} is in the dataset, so it is not held out; "
                                f"pick a scene other than {', '.join(sorted(scenes))}")
            out.append(HeldOutSpace(space, f"scene {space.scene} from {found}"))
        return out
    default = CONFIGS_DIR / DEFAULT_SPACE
    names = [Path(DEFAULT_SPACE).stem, *BUILTIN_SCENES]
    for name in dict.fromkeys(names):
        shipped = default if name == names[0] else CONFIGS_DIR / "perturbations" / f"{name}.yaml"
        if name not in scenes and shipped.is_file():
            return [HeldOutSpace(_load(shipped, "evaluation.held_out_spaces"), f"built-in scene {name}")]
    first = DatasetConfig.model_validate(store.attrs["dataset"]).spaces[0].space
    metal = {slot: MaterialSlot(choices=[MetalFamily()]) for slot in first.materials}
    space = first.model_copy(update={"materials": metal, "seed": first.seed + 1})
    return [HeldOutSpace(space, f"{first.scene} with every material metal (every built-in scene is in the dataset)")]


def held_out_dataset(store: DatasetStore, spaces: list[HeldOutSpace], count: int) -> DatasetConfig:
    """``count`` test items of every held-out space at ``store``'s render settings."""
    render = RenderSettings.model_validate(store.attrs["render"])
    return DatasetConfig(render=render, spaces=[SpaceItems(space=h.space, train_count=0, validation_count=0,
                                                           test_count=count) for h in spaces])


def held_out_store_path(cache_dir: str, cfg: DatasetConfig) -> str:
    """The cache store of ``cfg``'s items under ``cache_dir``, named by its render settings and spaces."""
    keys = [render_fingerprint(cfg), *(space_fingerprint(e.space) for e in cfg.spaces)]
    digest = hashlib.sha256("/".join(keys).encode()).hexdigest()[:16]
    return os.path.join(cache_dir, f"held-out-{digest}.zarr")
