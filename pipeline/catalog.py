"""What a work directory holds: the newest trained model and the newest complete dataset, for
the scheduled deployments (training on the newest data, nightly evaluation of the newest model).

Runs live at WORK_DIR/NAME/ (``pipeline.paths.RunPaths``); "newest" is by modification time of
the checkpoint file, or of the newest item completion marker of a store.
"""
from __future__ import annotations

from pathlib import Path

from pipeline.dataset.plan import planned_count
from pipeline.store import DatasetStore, StoreError
from pipeline.train.loop import CHECKPOINT_NAME


def newest_model(work_dir: str) -> str | None:
    """Path of the most recently written WORK_DIR/*/model/model.pt, or None when there is none."""
    found = sorted(Path(work_dir).glob(f"*/model/{CHECKPOINT_NAME}"), key=lambda p: p.stat().st_mtime)
    return str(found[-1]) if found else None


def is_complete(store: DatasetStore) -> bool:
    """Every item the store's spaces plan is complete."""
    n = planned_count(store.attrs)
    return n > 0 and len(store.complete_items()) >= n


def newest_complete_dataset(work_dir: str) -> str | None:
    """Path of the complete WORK_DIR/*/dataset.zarr whose contents changed last, or None."""
    best: tuple[float, str] | None = None
    for path in Path(work_dir).glob("*/dataset.zarr"):
        try:
            store = DatasetStore(str(path))
        except StoreError:
            continue
        if is_complete(store):
            mtime = max(p.stat().st_mtime for p in path.rglob("zarr.json"))  # group/array metadata
            if best is None or mtime > best[0]:
                best = (mtime, str(path))
    return best[1] if best else None
