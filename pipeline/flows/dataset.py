"""Flow ``generate-dataset``: one task per missing item, with retries; re-running resumes."""
from __future__ import annotations

from prefect import flow, task

from pipeline import progress
from pipeline.dataset import missing_items, open_store, plan_items, render_item
from pipeline.paths import RunPaths
from schemas.run import DatasetConfig, RunConfig


@task(retries=2, retry_delay_seconds=1, task_run_name="render-item-{index}")
def render_item_task(store_path: str, cfg: DatasetConfig, index: int, split: str) -> int:
    render_item(store_path, cfg, index, split)
    return index


@flow(name="generate-dataset", log_prints=True)
def generate_dataset(config: RunConfig, store_path: str | None = None) -> str:
    """Render every missing item of ``config.dataset`` into the store; returns its path."""
    path = store_path or RunPaths.of(config).store
    cfg = config.dataset
    store = open_store(path, cfg)
    todo = missing_items(store, cfg)
    total = len(plan_items(cfg))
    done = total - len(todo)
    progress.emit("render", done, total)
    futures = [render_item_task.submit(path, cfg, i, s) for i, s in todo]
    for fut in futures:
        fut.result()
        done += 1
        progress.emit("render", done, total)
    return path
