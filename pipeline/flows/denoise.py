"""Flow ``denoise-store``: a trained model applied to every complete item of a store (EXR out)."""
from __future__ import annotations

import os

from prefect import flow, task

from pipeline.core import progress
from pipeline.export.denoised import denoise_store as denoise
from pipeline.flows.scaling import gpu_slot
from pipeline.paths import RunPaths
from pipeline.train.loop import CHECKPOINT_NAME
from schemas.run import RunLocation


@task(task_run_name="denoise-store")
def denoise_task(model_path: str, store_path: str, out_dir: str, split: str | None, spps: list[int] | None,
                 device: str) -> str:
    with gpu_slot(device == "cuda"):
        return denoise(model_path, store_path, out_dir, split=split, spps=spps, device=device,
                       on_item=lambda done, total: progress.emit("denoise", done, total))


@flow(name="denoise-store")
def denoise_store(model_path: str | None = None, store_path: str | None = None, out_dir: str | None = None,
                  split: str | None = "validation", spps: list[int] | None = None, device: str = "cpu",
                  config: RunLocation = RunLocation()) -> str:
    """Denoise the store's complete items of ``split`` (None: all) at ``spps`` (default: every
    total spp) with the checkpoint at ``model_path``; the paths default to the run ``config``
    names (its model, its store, WORK_DIR/NAME/denoised). Returns the summary JSON path."""
    paths = RunPaths.of(config)
    return denoise_task(model_path or os.path.join(paths.model_dir, CHECKPOINT_NAME), store_path or paths.store,
                        out_dir or paths.denoised_dir, split, spps, device)
