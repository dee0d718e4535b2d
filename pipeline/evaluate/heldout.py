"""An item of a scene held out of training, rendered by the dataset stage itself.

The held-out space is, in order of preference: the configured perturbation space; the shipped
space (``configs/perturbations/<name>.yaml``) of another built-in scene than the training one;
the training space with every material slot made metal (an appearance never seen in training,
when no other scene has a space). The item
is rendered once into a cache store keyed by the dataset fingerprint and reused afterwards.
"""
from __future__ import annotations

import os
from pathlib import Path

from pipeline.dataset.build import fingerprint, open_store, render_item
from pipeline.scenes.library import BUILTIN_SCENES
from pipeline.store import DatasetStore
from pipeline.store.item import Item
from schemas.io import load
from schemas.run import DatasetConfig
from schemas.spec import MaterialSlot, MetalFamily, PerturbationSpace

#: Where the built-in scenes' perturbation spaces ship.
SPACES_DIR = Path(__file__).resolve().parents[2] / "configs" / "perturbations"
#: Index of the held-out item in its cache store (0 would be a training item there).
ITEM_INDEX = 1


def held_out_space(train: PerturbationSpace, path: str | None = None) -> tuple[PerturbationSpace, str]:
    """The space to draw the held-out item from, and a description of it."""
    if path is not None:
        space = load(path, PerturbationSpace)
        return space, f"scene {space.scene} from {path}"
    for name in BUILTIN_SCENES:
        shipped = SPACES_DIR / f"{name}.yaml"
        if name != train.scene and shipped.is_file():
            return load(shipped, PerturbationSpace), f"built-in scene {name}"
    metal = {slot: MaterialSlot(choices=[MetalFamily()]) for slot in train.materials}
    space = train.model_copy(update={"materials": metal, "seed": train.seed + 1})
    return space, f"{train.scene} with every material metal (no other scene has a space)"


def render_held_out(store: DatasetStore, space: PerturbationSpace, reference_spp: int, cache_dir: str) -> Item:
    """The held-out validation item at the store's resolution and ladder, rendered into (or read
    from) a store under ``cache_dir``."""
    base = DatasetConfig.model_validate(store.attrs["dataset"])
    cfg = base.model_copy(update={
        "space": space, "train_count": ITEM_INDEX, "validation_count": 1,
        "render": base.render.model_copy(update={"reference_spp": reference_spp}),
    })
    path = os.path.join(cache_dir, f"held-out-{fingerprint(cfg)}.zarr")
    open_store(path, cfg)
    render_item(path, cfg, ITEM_INDEX, "validation")
    return DatasetStore(path).read_item(ITEM_INDEX)
