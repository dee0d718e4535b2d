"""Flows ``evaluate-model`` (held-out items, every selected method -> HTML + JSON report, with
the headline published as Prefect artifacts) and ``nightly-evaluation`` (the newest model of the
work directory on the run's fixed validation set, appended to the nightly history)."""
from __future__ import annotations

import datetime as dt
import os

from prefect import flow, task
from prefect.artifacts import create_markdown_artifact, create_table_artifact

from pipeline.catalog import newest_model
from pipeline.evaluate import append_night
from pipeline.evaluate.stage import evaluate_store
from pipeline.evaluate.summary import headline_markdown
from pipeline.flows.dataset import generate_dataset
from pipeline.paths import RunPaths
from pipeline.train.loop import CHECKPOINT_NAME
from schemas.report import EvaluationReport
from schemas.run import RunConfig

HISTORY_DIR = "nightly"


@task(task_run_name="evaluate")
def evaluate_task(store_path: str, model_path: str | None, config: RunConfig, out_dir: str) -> tuple[str, str]:
    paths = RunPaths.of(config)
    patches = paths.patches if os.path.exists(paths.patches) else None
    return evaluate_store(store_path, model_path, config.evaluation, out_dir, patch_store=patches,
                          training=config.training)


def publish(report_json: str, report_html: str) -> None:
    """The report's headline as a markdown artifact and its result rows as a table artifact."""
    report = EvaluationReport.model_validate_json(open(report_json).read())
    create_markdown_artifact(f"Report: `{report_html}`\n\n{headline_markdown(report)}", key="evaluation-headline",
                             description="relMSE and time per spp of the headline methods")
    create_table_artifact([r.model_dump(mode="json") for r in report.results], key="evaluation-results",
                          description="every method, scene and spp")


@flow(name="evaluate-model")
def evaluate_model(config: RunConfig, model_path: str | None = None, store_path: str | None = None,
                   out_dir: str | None = None) -> dict[str, str]:
    """Evaluate ``model_path`` (default: the run's trained checkpoint) on the store's validation
    items (default: the run's store); returns the report paths."""
    paths = RunPaths.of(config)
    model = model_path or os.path.join(paths.model_dir, CHECKPOINT_NAME)
    html, js = evaluate_task(store_path or paths.store, model, config, out_dir or paths.report_dir)
    publish(js, html)
    return {"report_html": html, "report_json": js}


@flow(name="nightly-evaluation")
def nightly_evaluation(config: RunConfig, date: str | None = None) -> dict[str, str]:
    """Evaluate the newest checkpoint under ``config.work_dir`` on the run's validation set
    (rendered first if missing; the same items every night) and append the night (``date``,
    default today, UTC) to WORK_DIR/nightly/; returns the report paths and the history index."""
    model = newest_model(config.work_dir)
    if model is None:
        raise FileNotFoundError(f"no trained model under {config.work_dir!r}/*/model/{CHECKPOINT_NAME}; "
                                "run the train deployment first")
    day = date or dt.datetime.now(dt.UTC).date().isoformat()
    history = os.path.join(config.work_dir, HISTORY_DIR)
    store = generate_dataset(config)
    out = evaluate_model(config, model_path=model, store_path=store,
                         out_dir=os.path.join(history, "runs", day))
    return {**out, "history_index": append_night(history, out["report_json"], day)}
