"""Export of dataset items to interchange formats (multi-layer OpenEXR)."""
from pipeline.export.exr import CHANNEL_SUFFIXES, read_exr, read_exr_attrs, write_exr, write_item_exr

__all__ = ["CHANNEL_SUFFIXES", "read_exr", "read_exr_attrs", "write_exr", "write_item_exr"]
