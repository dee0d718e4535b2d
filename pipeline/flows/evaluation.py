"""Flow ``evaluate-model``: held-out items, noisy input vs model -> HTML + JSON report."""
from __future__ import annotations

import os

from prefect import flow, task

from pipeline.evaluate.stage import evaluate_store
from pipeline.paths import RunPaths
from pipeline.train.loop import CHECKPOINT_NAME
from schemas.run import RunConfig


@task(task_run_name="evaluate")
def evaluate_task(store_path: str, model_path: str, config: RunConfig, out_dir: str) -> tuple[str, str]:
    return evaluate_store(store_path, model_path, config.evaluation, out_dir)


@flow(name="evaluate-model")
def evaluate_model(config: RunConfig, model_path: str | None = None,
                   store_path: str | None = None) -> dict[str, str]:
    """Evaluate ``model_path`` (default: the run's trained checkpoint) on the store's validation
    items; returns the report paths."""
    paths = RunPaths.of(config)
    model = model_path or os.path.join(paths.model_dir, CHECKPOINT_NAME)
    html, js = evaluate_task(store_path or paths.store, model, config, paths.report_dir)
    return {"report_html": html, "report_json": js}
