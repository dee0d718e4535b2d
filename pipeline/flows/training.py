"""Flow ``train-model``: patch store -> KPCN checkpoint. On CUDA the task holds a ``gpu`` slot."""
from __future__ import annotations

from prefect import flow, task

from pipeline import progress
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
    """Train the configured model on the patch store; returns the checkpoint path."""
    paths = RunPaths.of(config)
    return train_task(patch_store or paths.patches, config.training, paths.model_dir)
