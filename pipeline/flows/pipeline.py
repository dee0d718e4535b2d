"""Flow ``run-pipeline``: generate-dataset -> extract-patches -> train-model -> evaluate-model,
or the stages up to ``until``: up to ``patches`` or ``train`` only the training and validation
items are rendered (the test items and their references are rendered by a run that evaluates)."""
from __future__ import annotations

import logging
from typing import Literal

from prefect import flow

from pipeline.flows.dataset import generate_dataset
from pipeline.flows.evaluation import evaluate_model, publish
from pipeline.flows.patches import extract_patches
from pipeline.flows.report_links import publish_link, report_link
from pipeline.flows.training import train_model
from schemas.run import TRAINING_SPLITS, RunConfig

Stage = Literal["dataset", "patches", "train", "evaluate"]
STAGES: tuple[Stage, ...] = ("dataset", "patches", "train", "evaluate")
log = logging.getLogger(__name__)


@flow(name="run-pipeline")
def run_pipeline(config: RunConfig, until: Stage = "evaluate", workers: int | None = None) -> dict[str, str]:
    """The pipeline as subflows, up to and including ``until``; the dataset renders on
    ``workers`` local processes (default: 1, rendering on every core). Returns the output paths
    {store, patches, model, report_html, report_json} of the stages run. The evaluation's
    artifacts (headline, results, report link) are published on this run too."""
    last = STAGES.index(until)
    splits = list(TRAINING_SPLITS) if until in ("patches", "train") else None
    out = {"store": generate_dataset(config, workers=workers, splits=splits)}
    log.info("dataset: %s", out["store"])
    if last >= 1:
        out["patches"] = extract_patches(config, store_path=out["store"])
        log.info("patches: %s", out["patches"])
    if last >= 2:
        out["model"] = train_model(config, patch_store=out["patches"], store_path=out["store"])
        log.info("model: %s", out["model"])
    if last >= 3:
        out.update(evaluate_model(config, model_path=out["model"], store_path=out["store"]))
        publish(out["report_json"], out["report_html"])
        publish_link(out["report_html"])
        log.info("report: %s", report_link(out["report_html"]))
    return out
