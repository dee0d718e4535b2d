"""Flow ``render-references``: the store's reference images. References are rendered with each
item (``pipeline.dataset.render_item``), so this renders whatever items are missing."""
from __future__ import annotations

from prefect import flow

from pipeline.flows.dataset import generate_dataset
from schemas.run import DatasetRun


@flow(name="render-references")
def render_references(config: DatasetRun, store_path: str | None = None) -> str:
    """Ensure every item of the store has its reference; returns the store path."""
    return generate_dataset(config, store_path=store_path)
