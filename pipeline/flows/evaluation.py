"""Flows ``evaluate-model`` and ``nightly-evaluation``.

``evaluate-model`` runs three kinds of task: ``render-held-out-N`` (the held-out items, rendered
like dataset items), ``train-sweep-NAME`` (one per model of the size sweep) and ``evaluate``,
which only scores (test and held-out items, every selected method, the stability suite, the
sweep's checkpoints) and writes the HTML + JSON report; the headline is published as Prefect
artifacts. GPU-bound tasks hold a slot of the ``gpu`` concurrency limit. ``nightly-evaluation``
evaluates the newest model of the work directory on the run's fixed test set and appends the
night to the nightly history."""
from __future__ import annotations

import datetime as dt
import os
from collections.abc import Iterator

from prefect import flow, task
from prefect.artifacts import create_markdown_artifact, create_table_artifact

from pipeline.catalog import newest_model
from pipeline.core import progress
from pipeline.dataset import PlannedItem, build_dataset, render_item
from pipeline.evaluate.heldout import held_out_dataset, held_out_store_path, store_dataset
from pipeline.evaluate.heldout_spaces import held_out_spaces
from pipeline.evaluate.history import append_night
from pipeline.evaluate.stage import SWEEP_DIR, evaluate_store
from pipeline.evaluate.summary import headline_markdown
from pipeline.evaluate.sweep import sweep_configs
from pipeline.flows.dataset import generate_dataset
from pipeline.flows.scaling import gpu_slot, is_cuda
from pipeline.paths import RunPaths
from pipeline.store import DatasetStore
from pipeline.train.device import resolve_device
from pipeline.train.loop import CHECKPOINT_NAME, train
from schemas.report import EvaluationReport
from schemas.run import DatasetConfig, EvaluationConfig, EvaluationRun, NightlyRun, TrainingConfig

HISTORY_DIR = "nightly"


def _on_gpu(device: str) -> bool:
    return resolve_device(device).type == "cuda"


@task(retries=2, retry_delay_seconds=1, task_run_name="render-held-out-{item.index}")
def render_held_out_task(store_path: str, cfg: DatasetConfig, item: PlannedItem, gpu: bool = False) -> int:
    with gpu_slot(gpu):
        render_item(store_path, cfg, item)
    return item.index


def _held_out_runner(gpu: bool):
    """A ``build_dataset`` item runner: one ``render-held-out`` task per item, in turn."""
    def run(path: str, cfg: DatasetConfig, items: list[PlannedItem]) -> Iterator[int]:
        for item in items:
            yield render_held_out_task(path, cfg, item, gpu)

    return run


@task(task_run_name="train-sweep-{name}")
def train_sweep_task(patch_store: str, cfg: TrainingConfig, out_dir: str, name: str) -> str:
    with gpu_slot(_on_gpu(cfg.device)):
        return train(patch_store, cfg, out_dir,
                     progress=lambda step, _loss: progress.emit(f"sweep {name}", step, cfg.steps))


@task(task_run_name="evaluate")
def evaluate_task(store_path: str, model_path: str | None, cfg: EvaluationConfig, out_dir: str,
                  held_out_store: str | None, sweep: dict[str, str]) -> tuple[str, str]:
    with gpu_slot(_on_gpu(cfg.device)):
        return evaluate_store(store_path, model_path, cfg, out_dir, held_out_store=held_out_store, sweep=sweep)


def publish(report_json: str, report_html: str) -> None:
    """The report's headline as a markdown artifact and its result rows as a table artifact."""
    report = EvaluationReport.model_validate_json(open(report_json).read())
    create_markdown_artifact(f"Report: `{report_html}`\n\n{headline_markdown(report)}", key="evaluation-headline",
                             description="relMSE and time per spp of the headline methods on the test items")
    create_table_artifact([r.model_dump(mode="json") for r in report.results], key="evaluation-results",
                          description="every method, scene and spp")


def _held_out(store_path: str, cfg: EvaluationConfig) -> str | None:
    """Render the held-out items beyond the store's own (``render-held-out`` tasks); their store's
    path, None without."""
    store = DatasetStore(store_path)
    spaces = held_out_spaces(cfg, store_dataset(store))
    if not spaces:
        return None
    dataset = held_out_dataset(store, spaces, cfg.held_out_count)
    path = held_out_store_path(store_path, dataset)
    return build_dataset(path, dataset, _held_out_runner(is_cuda(str(store.attrs.get("variant", "")))))


def _sweep(config: EvaluationRun, out_dir: str) -> dict[str, str]:
    """Train every model of the size sweep (``train-sweep`` tasks) on the run's patches."""
    grid = config.evaluation.model_sweep
    if not grid.enabled:
        return {}
    patches = RunPaths.of(config).patches
    if not os.path.exists(patches):
        raise FileNotFoundError(f"evaluation.model_sweep is enabled but the run has no patch store at {patches!r}; "
                                "run the extract-patches flow first, or disable the sweep")
    return {name: train_sweep_task(patches, cfg, os.path.join(out_dir, SWEEP_DIR, name), name)
            for name, cfg in sweep_configs(config.training, grid).items()}


@flow(name="evaluate-model")
def evaluate_model(config: EvaluationRun, model_path: str | None = None, store_path: str | None = None,
                   out_dir: str | None = None) -> dict[str, str]:
    """Evaluate ``model_path`` (default: the run's trained checkpoint) on the store's test items
    (default: the run's store) and the held-out items; returns the report paths."""
    paths = RunPaths.of(config)
    model = model_path or os.path.join(paths.model_dir, CHECKPOINT_NAME)
    store, out = store_path or paths.store, out_dir or paths.report_dir
    held_out = _held_out(store, config.evaluation)
    sweep = _sweep(config, out)
    html, js = evaluate_task(store, model, config.evaluation, out, held_out, sweep)
    publish(js, html)
    return {"report_html": html, "report_json": js}


@flow(name="nightly-evaluation")
def nightly_evaluation(config: NightlyRun, date: str | None = None) -> dict[str, str]:
    """Evaluate the newest checkpoint under ``config.work_dir`` on the run's test set (rendered
    first if missing; the same items every night) and append the night (``date``, default
    today, UTC) to WORK_DIR/nightly/; returns the report paths and the history index."""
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
