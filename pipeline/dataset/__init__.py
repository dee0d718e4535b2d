"""Dataset generation: plan items over every space, render each (pruned) into the store, resume
what is missing."""
from pipeline.dataset.build import build_dataset, missing_items, open_store, render_item, serial
from pipeline.dataset.plan import PlannedItem, plan_items, space_of

__all__ = ["PlannedItem", "build_dataset", "missing_items", "open_store", "plan_items", "render_item", "serial",
           "space_of"]
