"""The held-out items: ``test`` items of the held-out spaces (``heldout_spaces``) in one cache
store beside the evaluated store, at its render settings (keyed by them and the spaces), rendered
once with ``pipeline.dataset.render_item`` and reused by every later evaluation of that store."""
from __future__ import annotations

import hashlib
import os

from pipeline.dataset.plan import render_fingerprint, space_fingerprint
from pipeline.evaluate.heldout_spaces import HeldOutSpace
from pipeline.store import DatasetStore
from schemas.render import RenderSettings
from schemas.run import DatasetConfig, SpaceItems

#: Beside the evaluated store: the held-out items' cache stores.
HELD_OUT_DIR = "held-out"


def store_dataset(store: DatasetStore) -> DatasetConfig:
    """The dataset config a store records (every space it holds, loaded)."""
    return DatasetConfig.model_validate(store.attrs["dataset"])


def held_out_dataset(store: DatasetStore, spaces: list[HeldOutSpace], count: int) -> DatasetConfig:
    """``count`` test items of every held-out space at ``store``'s render settings."""
    render = RenderSettings.model_validate(store.attrs["render"])
    return DatasetConfig(render=render, spaces=[SpaceItems(space=h.space, train_count=0, validation_count=0,
                                                           test_count=count) for h in spaces])


def held_out_store_path(store_path: str, cfg: DatasetConfig) -> str:
    """The cache store of ``cfg``'s items: ``HELD_OUT_DIR`` beside the evaluated store (a run's
    ``WORK_DIR/NAME/held-out/``), named by its render settings and spaces."""
    keys = [render_fingerprint(cfg), *(space_fingerprint(e.space) for e in cfg.spaces)]
    digest = hashlib.sha256("/".join(keys).encode()).hexdigest()[:16]
    return os.path.join(os.path.dirname(store_path.rstrip("/")), HELD_OUT_DIR, f"held-out-{digest}.zarr")
