"""Flow ``extract-patches``: training items of a store -> augmented patch store. The task runs
on the Dask cluster at ``MCDP_DASK_ADDRESS`` when set."""
from __future__ import annotations

from prefect import flow, task

from pipeline.core import progress
from pipeline.flows.scaling import task_runner
from pipeline.patches.extract import extract_store
from pipeline.paths import RunPaths
from pipeline.store import DatasetStore
from schemas.run import PatchesRun


@task(retries=1, task_run_name="extract-patches")
def extract_task(store_path: str, config: PatchesRun, out_path: str) -> dict:
    return extract_store(DatasetStore(store_path), config.patches, out_path,
                         on_item=lambda done, total: progress.emit("patches", done, total))


@flow(name="extract-patches", task_runner=task_runner())
def extract_patches(config: PatchesRun, store_path: str | None = None, out_path: str | None = None) -> str:
    """Extract training patches from the store's training items (a patch store already made from
    the same items with the same settings is kept); returns the patch store path."""
    paths = RunPaths.of(config)
    out = out_path or paths.patches
    extract_task.submit(store_path or paths.store, config, out).result()
    return out
