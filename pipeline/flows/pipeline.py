"""Flow ``run-pipeline``: generate-dataset -> extract-patches -> train-model -> evaluate-model."""
from __future__ import annotations

from prefect import flow

from pipeline.flows.dataset import generate_dataset
from pipeline.flows.evaluation import evaluate_model
from pipeline.flows.patches import extract_patches
from pipeline.flows.training import train_model
from schemas.run import RunConfig


@flow(name="run-pipeline")
def run_pipeline(config: RunConfig) -> dict[str, str]:
    """The whole pipeline as subflows; returns the output paths
    {store, patches, model, report_html, report_json}."""
    store = generate_dataset(config)
    patches = extract_patches(config, store_path=store)
    model = train_model(config, patch_store=patches, store_path=store)
    report = evaluate_model(config, model_path=model, store_path=store)
    return {"store": store, "patches": patches, "model": model, **report}
