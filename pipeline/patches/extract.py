"""Patch extraction from training items into a zarr v3 patch store.

Per item and total spp, ``uniform_fraction * per_item`` (rounded half up) origins are uniform and
the rest come from dart throwing on the mean importance of each patch window (``importance``,
``sampling``); every patch is then augmented (``augment``).

Layout of the store (a zarr group): one float32 array per buffer name plus ``reference``, each
(N, P, P, C) with chunks (16, P, P, C); ``spp`` (N,) int32 total spp, ``item`` (N,) int32 item
index, ``origin`` (N, 2) int32 top-left (y, x) in the item before augmentation, ``importance``
(N,) float32 the patch's window importance over the image's mean window importance,
``by_importance`` (N,) bool (False: a uniform patch) and ``exposure`` (N,) float32 OIDN's
autoexposure of the item's whole noisy colour at the patch's spp (``pipeline.oidn.transfer``: an
OIDN network scales a training patch as OIDN scales the whole image it denoises). Attrs hold the counts (``sampling``,
``augment``). Patches are written in the order items arrive; each item's patches depend only on
(cfg.seed, item.index), never on the other items or their order. The store is built under a
temporary name next to ``out_path`` and renamed into place when complete, so ``out_path`` is either
absent, the previous store, or whole.
"""
from __future__ import annotations

import os
from collections import Counter
from collections.abc import Callable, Iterable, Iterator, Sequence

import numpy as np
import torch
import zarr

from pipeline.core import seeds
from pipeline.core.atomic import atomic_path
from pipeline.dataset.sound import sound_items
from pipeline.oidn.transfer import autoexposure
from pipeline.patches.augment import AugmentationStats, augment
from pipeline.patches.importance import importance_map, window_means
from pipeline.patches.sampling import DartStats, dart_throw, uniform_origins
from pipeline.store import DatasetStore
from pipeline.store.item import FEATURE_CHANNELS, Item, buffer_names
from schemas.run import PatchConfig

CHUNK = 16
FORMAT = "mcdp-patches"
FORMAT_VERSION = 3  # 3: per-patch whole-image ``exposure``
#: Patches are buffered and written in whole chunks, about this many bytes per write.
WRITE_BYTES = 32 * 2**20
#: Per-patch arrays besides the images: name -> (trailing shape, dtype).
PATCH_ATTRS: dict[str, tuple[tuple[int, ...], str]] = {
    "spp": ((), "int32"), "item": ((), "int32"), "origin": ((2,), "int32"),
    "importance": ((), "float32"), "by_importance": ((), "bool"), "exposure": ((), "float32"),
}


def image_channels() -> dict[str, int]:
    """Image array name -> channel count: every buffer (``_var`` like its feature), then ``reference``."""
    out = {name: FEATURE_CHANNELS[name.removesuffix("_var")] for name in buffer_names()}
    out["reference"] = 3
    return out


class SamplingStats:
    """What extraction kept: dart counts and the mean relative importance per kind of patch."""

    def __init__(self) -> None:
        self.darts = DartStats()
        self.importance: dict[str, list[float]] = {"uniform": [], "importance": []}

    def as_dict(self) -> dict:
        kept = {k: {"count": len(v), "mean_importance": float(np.mean(v)) if v else None}
                for k, v in self.importance.items()}
        return {**kept, "darts": self.darts.as_dict()}


def whole_exposure(color: np.ndarray) -> np.float32:
    """OIDN's autoexposure (a scalar) of the linear HDR image ``color`` (H, W, 3) float32."""
    return np.float32(autoexposure(torch.from_numpy(np.ascontiguousarray(color.transpose(2, 0, 1)))[None])[0])


def item_patches(item: Item, cfg: PatchConfig, aug_stats: AugmentationStats,
                 sampling: SamplingStats) -> Iterator[dict[str, np.ndarray]]:
    """``cfg.per_item`` augmented patches per total spp level of ``item``, each a dict of
    (P, P, C) float32 images plus the ``PATCH_ATTRS`` but ``item``; seeded by (cfg.seed, item.index)."""
    if item.reference is None:
        raise ValueError(f"item {item.index} has no reference; training items need one")
    height, width = item.reference.shape[:2]
    p = cfg.size
    if p > height or p > width:
        raise ValueError(f"patch size {p} exceeds item {item.index}'s {height}x{width}; lower patches.size")
    rng = seeds.keyed(cfg.seed, item.index)
    n_uniform = int(cfg.uniform_fraction * cfg.per_item + 0.5)
    for spp in item.total_spps:
        images = item.buffers(spp)
        exposure = whole_exposure(images["color"])
        scores = window_means(importance_map(images), p)
        relative = scores / max(float(scores.mean()), 1e-12)
        origins = np.concatenate([
            uniform_origins(scores, n_uniform, rng),
            dart_throw(scores, cfg.per_item - n_uniform, rng, cfg.spacing * p, sampling.darts),
        ])
        images["reference"] = item.reference
        for k, (y, x) in enumerate(origins):
            patch, aug = augment({n: v[y:y + p, x:x + p] for n, v in images.items()}, rng, cfg.rotate)
            aug_stats.add(aug)
            by_importance = k >= n_uniform
            sampling.importance["importance" if by_importance else "uniform"].append(float(relative[y, x]))
            patch.update(spp=np.int32(spp), origin=np.array([y, x], dtype=np.int32),
                         importance=np.float32(relative[y, x]), by_importance=np.bool_(by_importance),
                         exposure=exposure)
            yield patch


class _ChunkWriter:
    """Appends patches to the group's arrays in whole chunks, about ``WRITE_BYTES`` at a time."""

    def __init__(self, group: zarr.Group, size: int):
        channels = image_channels()
        shapes = {n: ((size, size, c), "float32") for n, c in channels.items()} | PATCH_ATTRS
        self.arrays = {n: group.create_array(n, shape=(0, *tail), chunks=(CHUNK, *tail), dtype=dtype)
                       for n, (tail, dtype) in shapes.items()}
        self.batch = CHUNK * max(1, WRITE_BYTES // (CHUNK * size * size * sum(channels.values()) * 4))
        self.pending: list[dict[str, np.ndarray]] = []
        self.count = 0

    def add(self, patch: dict[str, np.ndarray]) -> None:
        self.pending.append(patch)
        if len(self.pending) == self.batch:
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


def _write(items: Iterable[Item], cfg: PatchConfig, path: str, source: dict | None = None) -> dict:
    group = zarr.open_group(path, mode="w", zarr_format=3)
    writer = _ChunkWriter(group, cfg.size)
    aug_stats, sampling = AugmentationStats(), SamplingStats()
    used, skipped, spps, nonfinite = [], [], set(), 0
    per_scene: Counter[str] = Counter()
    for item in items:
        if item.split != "train":
            skipped.append(item.index)
            continue
        used.append(item.index)
        spps.update(item.total_spps)
        for patch in item_patches(item, cfg, aug_stats, sampling):
            patch["item"] = np.int32(item.index)
            nonfinite += _nonfinite(patch)
            writer.add(patch)
            per_scene[str(item.attrs.get("scene", "?"))] += 1
    writer.flush()
    if writer.count == 0:
        raise ValueError(f"no training items among the inputs (skipped non-train items {skipped})")
    stats = {
        "format": FORMAT, "version": FORMAT_VERSION, "config": cfg.model_dump(), "count": writer.count,
        "items": sorted(used), "skipped_items": sorted(skipped), "spps": sorted(spps), "scenes": dict(per_scene),
        "arrays": list(writer.arrays), "augment": aug_stats.as_dict(), "sampling": sampling.as_dict(),
        "nonfinite": nonfinite, **({"source": source} if source is not None else {}),
    }
    group.attrs.update(stats)
    return stats


def extract_patches(items: Iterable[Item], cfg: PatchConfig, out_path: str, source: dict | None = None) -> dict:
    """Write the patch store for the training items of ``items`` to ``out_path`` (replacing any
    store there) and return its stats (also stored as the group's attrs; ``source`` says which
    dataset they came from)."""
    out_path = os.path.abspath(out_path)
    with atomic_path(out_path) as tmp:
        stats = _write(items, cfg, str(tmp), source)
    return {**stats, "path": out_path}


def store_source(store: DatasetStore, scenes: Sequence[str] | None = None) -> dict:
    """What a patch store of ``store``'s training items (of ``scenes`` only, unless None) depends
    on: the store's render fingerprint, its spaces' fingerprints and those training items (every
    planned one: a missing or damaged one is a StoreError naming it, never skipped)."""
    items = sound_items(store, "train")
    if scenes is not None:
        items = [i for i in items if store.item_attrs(i).get("scene") in set(scenes)]
    return {"render_fingerprint": store.attrs.get("fingerprint"),
            "spaces": [s.get("fingerprint") for s in store.attrs.get("spaces", [])], "items": items}


def extract_store(store: DatasetStore, cfg: PatchConfig, out_path: str,
                  on_item: Callable[[int, int], None] | None = None, scenes: Sequence[str] | None = None) -> dict:
    """The patch store of ``store``'s training items (of ``scenes`` only, unless None) at
    ``out_path``: reused as it is when it was extracted from the same items with the same
    settings (stats get ``reused: True``), else written afresh (``on_item(done, total)`` after
    each item). Every item is verified: a planned training item that is missing or fails its
    attributes or checksums is a StoreError naming it, and nothing is written."""
    source = store_source(store, scenes)
    try:
        attrs = dict(zarr.open_group(out_path, mode="r").attrs)
    except (FileNotFoundError, zarr.errors.GroupNotFoundError, ValueError):
        attrs = {}
    if (attrs.get("format") == FORMAT and attrs.get("version") == FORMAT_VERSION and attrs.get("source") == source
            and attrs.get("config") == cfg.model_dump()):
        return {**attrs, "path": os.path.abspath(out_path), "reused": True}
    indices = source["items"]

    def items() -> Iterator[Item]:
        for n, i in enumerate(indices, 1):
            yield store.read_item(i)
            if on_item is not None:
                on_item(n, len(indices))

    return extract_patches(items(), cfg, out_path, source)
