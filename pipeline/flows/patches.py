"""Flow ``extract-patches``: training items of a store -> augmented patch store. The task runs
on the Dask cluster at ``MCDP_DASK_ADDRESS`` when set."""
from __future__ import annotations

from prefect import flow, task

from pipeline.core import progress
from pipeline.flows.scaling import task_runner
from pipeline.patches.extract import extract_patches as extract
from pipeline.paths import RunPaths
from pipeline.store import DatasetStore
from schemas.run import RunConfig


@task(retries=1, task_run_name="extract-patches")
def extract_task(store_path: str, config: RunConfig, out_path: str) -> dict:
    store = DatasetStore(store_path)
    items = (store.read_item(i) for i in store.complete_items("train"))
    return extract(items, config.patches, out_path)


@flow(name="extract-patches", task_runner=task_runner())
def extract_patches(config: RunConfig, store_path: str | None = None, out_path: str | None = None) -> str:
    """Extract training patches from the store's training items; returns the patch store path."""
    paths = RunPaths.of(config)
    out = out_path or paths.patches
    progress.emit("patches", 0, 1)
    extract_task.submit(store_path or paths.store, config, out).result()
    progress.emit("patches", 1, 1)
    return out
