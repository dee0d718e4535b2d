"""Random patch extraction from training items into a zarr v3 patch store.

Layout of the store (a zarr group): one float32 array per buffer name plus ``reference``, each
(N, P, P, C) with chunks (16, P, P, C); ``spp`` (N,) int32 total spp, ``item`` (N,) int32 item
index, ``origin`` (N, 2) int32 top-left (y, x) in the item before mirroring. Patches are written in
the order items arrive; each item's patches depend only on (cfg.seed, item.index), never on the
other items or their order. The store is built under a temporary name next to ``out_path`` and
renamed into place when complete, so ``out_path`` is either absent, the previous store, or whole.
"""
from __future__ import annotations

import os
import shutil
import uuid
from collections.abc import Iterable, Iterator

import numpy as np
import zarr

from pipeline.patches.augment import AugmentationStats, augment
from pipeline.store.item import FEATURE_CHANNELS, Item, buffer_names
from schemas.run import PatchConfig

CHUNK = 16
FORMAT = "mcdp-patches"
FORMAT_VERSION = 1


def image_channels() -> dict[str, int]:
    """Image array name -> channel count: every buffer (``_var`` like its feature), then ``reference``."""
    out = {name: FEATURE_CHANNELS[name.removesuffix("_var")] for name in buffer_names()}
    out["reference"] = 3
    return out


def item_patches(item: Item, cfg: PatchConfig, stats: AugmentationStats) -> Iterator[dict[str, np.ndarray]]:
    """``cfg.per_item`` augmented patches per total spp level of ``item``, each a dict of
    (P, P, C) float32 images plus ``spp`` and ``origin``; seeded by (cfg.seed, item.index)."""
    if item.reference is None:
        raise ValueError(f"item {item.index} has no reference; training items need one")
    height, width = item.reference.shape[:2]
    p = cfg.size
    if p > height or p > width:
        raise ValueError(f"patch size {p} exceeds item {item.index}'s {height}x{width}; lower patches.size")
    rng = np.random.default_rng([cfg.seed, item.index])
    for spp in item.total_spps:
        images = item.buffers(spp)
        images["reference"] = item.reference
        for _ in range(cfg.per_item):
            y, x = int(rng.integers(0, height - p + 1)), int(rng.integers(0, width - p + 1))
            patch, aug = augment({k: v[y:y + p, x:x + p] for k, v in images.items()}, rng)
            stats.add(aug)
            patch["spp"] = np.int32(spp)
            patch["origin"] = np.array([y, x], dtype=np.int32)
            yield patch


class _ChunkWriter:
    """Appends patches to the group's arrays, one whole chunk at a time."""

    def __init__(self, group: zarr.Group, size: int):
        channels = image_channels()
        self.arrays = {n: group.create_array(n, shape=(0, size, size, c), chunks=(CHUNK, size, size, c),
                                             dtype="float32") for n, c in channels.items()}
        self.arrays["spp"] = group.create_array("spp", shape=(0,), chunks=(CHUNK,), dtype="int32")
        self.arrays["item"] = group.create_array("item", shape=(0,), chunks=(CHUNK,), dtype="int32")
        self.arrays["origin"] = group.create_array("origin", shape=(0, 2), chunks=(CHUNK, 2), dtype="int32")
        self.pending: list[dict[str, np.ndarray]] = []
        self.count = 0

    def add(self, patch: dict[str, np.ndarray]) -> None:
        self.pending.append(patch)
        if len(self.pending) == CHUNK:
            self.flush()

    def flush(self) -> None:
        if not self.pending:
            return
        n = len(self.pending)
        for name, arr in self.arrays.items():
            arr.resize((self.count + n, *arr.shape[1:]))
            arr[self.count:self.count + n] = np.stack([p[name] for p in self.pending])
        self.count += n
        self.pending = []


def _nonfinite(patch: dict[str, np.ndarray]) -> int:
    return int(sum((~np.isfinite(v)).sum() for v in patch.values() if v.dtype == np.float32))


def _write(items: Iterable[Item], cfg: PatchConfig, path: str) -> dict:
    group = zarr.open_group(path, mode="w", zarr_format=3)
    writer = _ChunkWriter(group, cfg.size)
    aug_stats = AugmentationStats()
    used, skipped, spps, nonfinite = [], [], set(), 0
    for item in items:
        if item.split != "train":
            skipped.append(item.index)
            continue
        used.append(item.index)
        spps.update(item.total_spps)
        for patch in item_patches(item, cfg, aug_stats):
            patch["item"] = np.int32(item.index)
            nonfinite += _nonfinite(patch)
            writer.add(patch)
    writer.flush()
    if writer.count == 0:
        raise ValueError(f"no training items among the inputs (skipped non-train items {skipped})")
    stats = {
        "format": FORMAT, "version": FORMAT_VERSION, "config": cfg.model_dump(), "count": writer.count,
        "items": sorted(used), "skipped_items": sorted(skipped), "spps": sorted(spps),
        "arrays": list(writer.arrays), "augment": aug_stats.as_dict(), "nonfinite": nonfinite,
    }
    group.attrs.update(stats)
    return stats


def extract_patches(items: Iterable[Item], cfg: PatchConfig, out_path: str) -> dict:
    """Write the patch store for the training items of ``items`` to ``out_path`` (replacing any
    store there) and return its stats (also stored as the group's attrs)."""
    out_path = os.path.abspath(out_path)
    tag = uuid.uuid4().hex[:8]
    tmp, old = f"{out_path}.tmp-{tag}", f"{out_path}.old-{tag}"
    try:
        stats = _write(items, cfg, tmp)
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise
    if os.path.exists(out_path):
        os.rename(out_path, old)
    os.rename(tmp, out_path)
    shutil.rmtree(old, ignore_errors=True)
    return {**stats, "path": out_path}
