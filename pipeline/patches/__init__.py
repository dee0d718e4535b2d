"""Training patches: augmentation, extraction into a zarr v3 patch store, chunk-aligned loading."""
from pipeline.patches.augment import Augmentation, apply_augmentation, augment
from pipeline.patches.dataset import PatchChunks, iterate_batches
from pipeline.patches.extract import extract_patches

__all__ = ["Augmentation", "PatchChunks", "apply_augmentation", "augment", "extract_patches", "iterate_batches"]
