"""The zarr v3 dataset store: the data contract between stages (see docs/dataset-format.md)."""
from pipeline.store.item import FEATURE_CHANNELS, Item, buffer_names
from pipeline.store.layout import (
    DatasetStore,
    StoreError,
)

__all__ = ["FEATURE_CHANNELS", "DatasetStore", "Item", "StoreError", "buffer_names"]
