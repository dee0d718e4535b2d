"""Flows ``train-model`` (patch store -> checkpoint; on CUDA the task holds a ``gpu`` slot) and
``scheduled-training`` (the newest complete dataset of the work directory -> patches -> model)."""
from __future__ import annotations

import logging
import os
from pathlib import Path

from prefect import flow, task

from pipeline.catalog import newest_complete_dataset
from pipeline.core import progress
from pipeline.flows.patches import extract_patches
from pipeline.flows.scaling import gpu_slot
from pipeline.paths import RunPaths
from pipeline.store import DatasetStore
from pipeline.train.checkpoint import read_checkpoint
from pipeline.train.device import resolve_device
from pipeline.train.loop import train
from schemas.run import ScheduledTrainingRun, TrainingConfig, TrainingRun

log = logging.getLogger(__name__)


@task(task_run_name="train")
def train_task(patch_store: str, cfg: TrainingConfig, out_dir: str, validation_store: str | None) -> str:
    with gpu_slot(resolve_device(cfg.device).type == "cuda"):
        model = train(patch_store, cfg, out_dir, validation=validation_store,
                      progress=lambda step, _loss: progress.emit("train", step, cfg.total_steps))
    extra = read_checkpoint(model)["extra"]
    if extra.get("stopped_by") not in (None, "steps"):  # the bar's last line says why it stopped short
        progress.emit(f"train (stopped by {extra['stopped_by'].replace('_', ' ')})", extra["steps"], cfg.total_steps)
    return model


def validation_store(store_path: str) -> str | None:
    """``store_path`` when it holds complete validation items (early stopping, ``best.pt``), else
    None with a warning: the run then keeps its last model."""
    if os.path.exists(store_path) and DatasetStore(store_path).complete_items("validation"):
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
                      validation_store(store_path or paths.store))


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
