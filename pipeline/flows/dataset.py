"""Flow ``generate-dataset``: one task per missing item, with retries; re-running resumes.
Tasks run on the Dask cluster at ``MCDP_DASK_ADDRESS`` when set; with a CUDA variant each needs
a Dask ``GPU`` resource and a slot of the ``gpu`` concurrency limit."""
from __future__ import annotations

from prefect import flow, task

from pipeline.core import progress
from pipeline.dataset import missing_items, open_store, plan_items, render_item
from pipeline.flows.scaling import gpu_placement, gpu_slot, is_cuda, task_runner
from pipeline.paths import RunPaths
from schemas.io import load
from schemas.run import DatasetConfig, RunConfig
from schemas.spec import PerturbationSpace


@task(retries=2, retry_delay_seconds=1, task_run_name="render-item-{index}")
def render_item_task(store_path: str, cfg: DatasetConfig, index: int, split: str, gpu: bool = False) -> int:
    with gpu_slot(gpu):
        render_item(store_path, cfg, index, split)
    return index


@flow(name="generate-dataset", log_prints=True, task_runner=task_runner())
def generate_dataset(config: RunConfig, store_path: str | None = None) -> str:
    """Render every missing item of ``config.dataset`` into the store (default
    WORK_DIR/NAME/dataset.zarr, or any fsspec URL); returns its path."""
    path = store_path or RunPaths.of(config).store
    cfg = config.dataset
    if isinstance(cfg.space, str):  # a path typed into a form: resolved where the flow runs
        cfg = cfg.model_copy(update={"space": load(cfg.space, PerturbationSpace)})
    store = open_store(path, cfg)
    gpu = is_cuda(str(store.attrs["variant"]))
    todo = missing_items(store, cfg)
    total = len(plan_items(cfg))
    done = total - len(todo)
    progress.emit("render", done, total)
    with gpu_placement(gpu):
        futures = [render_item_task.submit(path, cfg, i, s, gpu) for i, s in todo]
    for fut in futures:
        fut.result()
        done += 1
        progress.emit("render", done, total)
    return path
