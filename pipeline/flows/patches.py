"""Flow ``extract-patches``: training items of a store -> augmented patch store. The task runs
on the Dask cluster at ``MCDP_DASK_ADDRESS`` when set."""
from __future__ import annotations

from prefect import flow, task

from pipeline.flows.compose import SERIAL
from pipeline.flows.scaling import task_runner
from pipeline.paths import RunPaths
from schemas.run import PatchConfig, PatchesRun


@task(retries=1, task_run_name="extract-patches")
def extract_task(store_path: str, cfg: PatchConfig, out_path: str, scenes: list[str] | None = None) -> str:
    """The step ``extract`` of ``pipeline.flows.compose`` as a task."""
    return SERIAL.extract(store_path, cfg, out_path, scenes)


@flow(name="extract-patches", task_runner=task_runner())
def extract_patches(config: PatchesRun, store_path: str | None = None, out_path: str | None = None) -> str:
    """Extract training patches from the store's training items (a patch store already made from
    the same items with the same settings is kept); returns the patch store path."""
    paths = RunPaths.of(config)
    out = out_path or paths.patches
    extract_task.submit(store_path or paths.store, config.patches, out).result()
    return out
