"""Flows ``evaluate-model`` and ``nightly-evaluation``.

``evaluate-model`` runs ``pipeline.flows.compose.evaluate_run`` with three kinds of task:
``render-held-out-N`` (the held-out items, rendered as dataset items are), ``train-sweep-NAME``
(one per model of the size sweep) and ``evaluate``, which only scores (test and held-out items,
every selected method, the stability suite, the sweep's checkpoints) and writes the HTML + JSON
report; the headline is published as Prefect artifacts. GPU-bound tasks hold a slot of the
``gpu`` concurrency limit. ``nightly-evaluation`` evaluates the newest model of the work
directory on the run's fixed test set and appends the night to the nightly history."""
from __future__ import annotations

import datetime as dt
import os

from prefect import flow, task
from prefect.artifacts import create_markdown_artifact, create_table_artifact

from pipeline.catalog import newest_model
from pipeline.flows.compose import SERIAL, Steps, evaluate_run
from pipeline.flows.dataset import generate_dataset, render_store
from pipeline.flows.patches import extract_task
from pipeline.flows.scaling import gpu_slot
from pipeline.flows.training import train_task
from pipeline.paths import RunPaths
from pipeline.report.history import append_night
from pipeline.report.summary import headline_markdown
from pipeline.train.device import resolve_device
from pipeline.train.loop import CHECKPOINT_NAME
from schemas.report import EvaluationReport
from schemas.run import EVALUATION_SPLITS, EvaluationConfig, EvaluationRun, NightlyRun

HISTORY_DIR = "nightly"


@task(task_run_name="evaluate")
def evaluate_task(store_path: str, model_path: str | None, cfg: EvaluationConfig, out_dir: str,
                  held_out_store: str | None, sweep: dict[str, str]) -> tuple[str, str]:
    """The step ``score`` of ``pipeline.flows.compose`` as a task; on CUDA it holds a ``gpu`` slot."""
    with gpu_slot(resolve_device(cfg.device).type == "cuda"):
        return SERIAL.score(store_path, model_path, cfg, out_dir, held_out_store, sweep)


#: The compositions' steps as tasks (``render-KIND-N``, ``extract-patches``, ``train-sweep-NAME``, ``evaluate``).
TASKS = Steps(render=render_store, extract=extract_task, train=train_task, score=evaluate_task)


def publish(report_json: str, report_html: str) -> None:
    """The report's headline as a markdown artifact and its result rows as a table artifact."""
    report = EvaluationReport.model_validate_json(open(report_json).read())
    create_markdown_artifact(f"Report: `{report_html}`\n\n{headline_markdown(report)}", key="evaluation-headline",
                             description="relMSE and time per spp of the headline methods on the test items")
    create_table_artifact([r.model_dump(mode="json") for r in report.results], key="evaluation-results",
                          description="every method, scene and spp")


@flow(name="evaluate-model")
def evaluate_model(config: EvaluationRun, model_path: str | None = None, store_path: str | None = None,
                   out_dir: str | None = None) -> dict[str, str]:
    """Evaluate ``model_path`` (default: the run's trained checkpoint) on the store's test items
    (default: the run's store) and the held-out items; returns the report paths."""
    paths = RunPaths.of(config)
    model = model_path or os.path.join(paths.model_dir, CHECKPOINT_NAME)
    html, js = evaluate_run(store_path or paths.store, model, config.evaluation, out_dir or paths.report_dir,
                            config.training, paths.patches, TASKS)
    publish(js, html)
    return {"report_html": html, "report_json": js}


@flow(name="nightly-evaluation")
def nightly_evaluation(config: NightlyRun, date: str | None = None) -> dict[str, str]:
    """Evaluate the newest checkpoint under ``config.work_dir`` on the run's test set (its
    validation and test items rendered first where missing; the same items every night) and
    append the night (``date``, default today, UTC) to WORK_DIR/nightly/; returns the report
    paths and the history index."""
    model = newest_model(config.work_dir)
    if model is None:
        raise FileNotFoundError(f"no trained model under {config.work_dir!r}/*/model/{CHECKPOINT_NAME}; "
                                "run the train deployment first")
    day = date or dt.datetime.now(dt.UTC).date().isoformat()
    history = os.path.join(config.work_dir, HISTORY_DIR)
    store = generate_dataset(config, splits=list(EVALUATION_SPLITS))
    out = evaluate_model(config, model_path=model, store_path=store,
                         out_dir=os.path.join(history, "runs", day))
    return {**out, "history_index": append_night(history, out["report_json"], day)}
