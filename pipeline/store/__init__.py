"""The zarr v3 dataset store: the data contract between stages (see docs/dataset-format.md)."""
from pipeline.store.item import (
    FEATURE_CHANNELS,
    PACKED_WIDTH,
    Item,
    buffer_names,
    buffer_slices,
    pack_half,
    packed_channels,
    unpack_half,
)
from pipeline.store.layout import (
    COMPLETE,
    DatasetStore,
    StoreError,
)

__all__ = ["COMPLETE", "FEATURE_CHANNELS", "PACKED_WIDTH", "DatasetStore", "Item", "StoreError", "buffer_names",
           "buffer_slices", "pack_half", "packed_channels", "unpack_half"]
