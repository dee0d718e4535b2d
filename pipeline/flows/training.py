"""Flows ``train-model`` (patch store -> checkpoint; on CUDA the task holds a ``gpu`` slot) and
``scheduled-training`` (the newest complete dataset of the work directory -> patches -> model)."""
from __future__ import annotations

from pathlib import Path

from prefect import flow, task

from pipeline.catalog import newest_complete_dataset
from pipeline.core import progress
from pipeline.flows.patches import extract_patches
from pipeline.flows.scaling import gpu_slot
from pipeline.paths import RunPaths
from pipeline.train.device import resolve_device
from pipeline.train.loop import train
from schemas.run import RunConfig, TrainingConfig


@task(task_run_name="train")
def train_task(patch_store: str, cfg: TrainingConfig, out_dir: str) -> str:
    with gpu_slot(resolve_device(cfg.device).type == "cuda"):
        return train(patch_store, cfg, out_dir,
                     progress=lambda step, _loss: progress.emit("train", step, cfg.steps))


@flow(name="train-model")
def train_model(config: RunConfig, patch_store: str | None = None) -> str:
    """Train ``config.training`` on the patch store (default: the run's); resumes from the last
    checkpoint of the same configuration; returns the checkpoint path."""
    paths = RunPaths.of(config)
    return train_task(patch_store or paths.patches, config.training, paths.model_dir)


@flow(name="scheduled-training")
def train_on_newest(config: RunConfig) -> dict[str, str]:
    """Extract patches (``config.patches``) from the newest complete dataset under
    ``config.work_dir`` and train ``config.training`` on them into the run's model directory;
    returns {store, patches, model}."""
    store = newest_complete_dataset(config.work_dir)
    if store is None:
        raise FileNotFoundError(f"no complete dataset under {config.work_dir!r}/*/dataset.zarr; "
                                "run the generate-dataset deployment first")
    patches = extract_patches(config, store_path=store, out_path=str(Path(store).with_name("patches.zarr")))
    return {"store": store, "patches": patches, "model": train_model(config, patch_store=patches)}
