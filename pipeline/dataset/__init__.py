"""Dataset generation: plan items, render each into the store, resume what is missing."""
from pipeline.dataset.build import build_dataset, missing_items, open_store, plan_items, render_item

__all__ = ["build_dataset", "missing_items", "open_store", "plan_items", "render_item"]
