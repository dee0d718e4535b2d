"""Flows ``train-model`` (patch store -> checkpoint; on CUDA the task holds a ``gpu`` slot) and
``scheduled-training`` (the newest complete dataset of the work directory -> patches -> model)."""
from __future__ import annotations

import logging
import os
from pathlib import Path

from prefect import flow, task

from pipeline.catalog import newest_complete_dataset
from pipeline.dataset.plan import planned_splits
from pipeline.flows.compose import SERIAL
from pipeline.flows.patches import extract_patches
from pipeline.flows.scaling import gpu_slot
from pipeline.paths import RunPaths
from pipeline.store import DatasetStore
from pipeline.train.device import resolve_device
from pipeline.train.validate import Validation
from schemas.run import ScheduledTrainingRun, TrainingConfig, TrainingRun

log = logging.getLogger(__name__)


@task(task_run_name="{name}")
def train_task(patch_store: str, cfg: TrainingConfig, out_dir: str, name: str = "train",
               validation: Validation = None) -> str:
    """The step ``train`` of ``pipeline.flows.compose`` as a task named ``name`` (its progress
    too); on CUDA it holds a ``gpu`` slot."""
    with gpu_slot(resolve_device(cfg.device).type == "cuda"):
        return SERIAL.train(patch_store, cfg, out_dir, name, validation)


def validation_store(store_path: str) -> str | None:
    """``store_path`` when its spaces plan validation items (early stopping, ``best.pt``; a
    damaged one then stops the training, naming it) or it holds complete ones, else None with a
    warning: the run then keeps its last model."""
    store = DatasetStore(store_path) if os.path.exists(store_path) else None
    if store is not None and ("validation" in planned_splits(store.attrs).values()
                              or store.complete_items("validation")):
        return store_path
    log.warning("%s has no complete validation items: training without validation (no best.pt, no early "
                "stopping); give the dataset a validation_count", store_path)
    return None


@flow(name="train-model")
def train_model(config: TrainingRun, patch_store: str | None = None, store_path: str | None = None) -> str:
    """Train ``config.training`` on the patch store (default: the run's), validating on the
    dataset store's validation items (default: the run's store) for early stopping and
    ``best.pt``; resumes from the last checkpoint of the same configuration; returns the path of
    the run's model (the best validated one)."""
    paths = RunPaths.of(config)
    return train_task(patch_store or paths.patches, config.training, paths.model_dir,
                      validation=validation_store(store_path or paths.store))


@flow(name="scheduled-training")
def train_on_newest(config: ScheduledTrainingRun) -> dict[str, str]:
    """Extract patches (``config.patches``) from the newest complete dataset under
    ``config.work_dir`` and train ``config.training`` on them into the run's model directory;
    returns {store, patches, model}."""
    store = newest_complete_dataset(config.work_dir)
    if store is None:
        raise FileNotFoundError(f"no complete dataset under {config.work_dir!r}/*/dataset.zarr; "
                                "run the generate-dataset deployment first")
    patches = extract_patches(config, store_path=store, out_path=str(Path(store).with_name("patches.zarr")))
    return {"store": store, "patches": patches, "model": train_model(config, patch_store=patches, store_path=store)}
