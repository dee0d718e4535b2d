"""Zarr v3 layout of a dataset store (documented in docs/dataset-format.md).

    dataset.zarr/                 attrs: format, layout_version, fingerprint, spec, render, ...
      items/000017/               attrs: perturbation, split, seeds, timings, nonfinite, ladder,
                                         reference, status ("complete" is written last)
        A (L, H, W, 22)           float32 packed half: every buffer's channels, in
                                  ``buffer_names()`` order (attrs: channels, buffers)
        B (L, H, W, 22)
        reference (H, W, 3)       float32

Every item is its own group of three arrays (the halves chunked per rung): one writer owns an
item whole, so concurrent workers never touch the same storage object. Readers only see items whose
``status`` is ``complete``; re-writing an item first deletes whatever a dead writer left.
"""
from __future__ import annotations

import json
from typing import Any

import numpy as np
import zarr
from zarr.codecs import BloscCodec

from pipeline.store.item import (
    FEATURE_CHANNELS,
    PACKED_WIDTH,
    Item,
    buffer_slices,
    pack_half,
    packed_channels,
    unpack_half,
)

FORMAT = "mcdp-dataset/1"
#: 2: one packed (L, H, W, 22) array per half (1 had one array per buffer).
LAYOUT_VERSION = 2
COMPLETE = "complete"
#: Measured on a 128x128 item (docs/dataset-format.md): lz4 without shuffle compresses the packed
#: halves 1.84x (byte shuffle: 1.61x, and 15% more encode CPU); zstd-1 2.3x at twice the CPU.
_COMPRESSORS = (BloscCodec(cname="lz4", clevel=5, shuffle="noshuffle"),)
#: Chunks are written even when they hold only the fill value: skips zarr's scan of every chunk
#: for that (about a third of a half's write time); a reader sees the same values either way.
_ARRAY_CONFIG = {"write_empty_chunks": True}


class StoreError(RuntimeError):
    """A store that cannot be used as asked (missing, wrong format, different spec)."""


def _item_key(index: int) -> str:
    return f"items/{index:06d}"


class DatasetStore:
    """A dataset store at ``path`` (a local path or any URL zarr accepts)."""

    def __init__(self, path: str):
        self.path = str(path)
        try:
            self._root = zarr.open_group(self.path, mode="r+")
        except FileNotFoundError:
            raise StoreError(f"no dataset store at {self.path!r}; run `mcdp run CONFIG` to create one") from None
        if self._root.attrs.get("format") != FORMAT:
            raise StoreError(f"{self.path!r} is not an mcdp dataset store (attrs.format != {FORMAT!r})")
        if self._root.attrs.get("layout_version", 1) != LAYOUT_VERSION:
            raise StoreError(f"{self.path!r} has item layout {self._root.attrs.get('layout_version', 1)}, "
                             f"this code reads layout {LAYOUT_VERSION}; delete it and re-run the dataset")

    @classmethod
    def create(cls, path: str, attrs: dict[str, Any]) -> DatasetStore:
        """Create the store with dataset ``attrs`` (must hold a ``fingerprint``), or open an
        existing one made from the same fingerprint; a different one is an error."""
        try:
            root = zarr.open_group(str(path), mode="r")
            existing = root.attrs.get("fingerprint")
            if existing != attrs["fingerprint"]:
                raise StoreError(
                    f"store {path!r} was made from a different spec/render settings "
                    f"(fingerprint {existing} != {attrs['fingerprint']}); use another path or delete it")
        except (FileNotFoundError, zarr.errors.GroupNotFoundError):
            root = zarr.open_group(str(path), mode="w",
                                   attributes={"format": FORMAT, "layout_version": LAYOUT_VERSION, **attrs})
            root.require_group("items")
        return cls(path)

    @property
    def attrs(self) -> dict[str, Any]:
        return dict(self._root.attrs)

    def update_attrs(self, attrs: dict[str, Any]) -> None:
        """Merge ``attrs`` into the root attributes (one metadata write; the dataset layer records
        the space list there when spaces are appended)."""
        self._root.update_attributes(attrs)

    def item_indices(self) -> list[int]:
        """Indices of every item group present, complete or not."""
        if "items" not in self._root:
            return []
        return sorted(int(k) for k in self._root["items"].group_keys())

    def item_attrs(self, index: int) -> dict[str, Any] | None:
        """The item's attributes, or None when absent or unreadable (a dead writer's leftover)."""
        try:
            return dict(zarr.open_group(self.path, path=_item_key(index), mode="r").attrs)
        except (FileNotFoundError, KeyError, json.JSONDecodeError, zarr.errors.GroupNotFoundError):
            return None

    def is_complete(self, index: int) -> bool:
        attrs = self.item_attrs(index)
        return attrs is not None and attrs.get("status") == COMPLETE

    def complete_items(self, split: str | None = None) -> list[int]:
        """Complete items, optionally only those of ``split`` ('train', 'validation' or 'test')."""
        out = []
        for i in self.item_indices():
            a = self.item_attrs(i)
            if a is not None and a.get("status") == COMPLETE and (split is None or a.get("split") == split):
                out.append(i)
        return out

    def write_item(self, index: int, halves: dict[str, dict[str, np.ndarray] | np.ndarray],
                   reference: np.ndarray | None, attrs: dict[str, Any]) -> None:
        """Write one item whole: arrays first, then attrs with ``status: complete``.
        ``halves['A'|'B']`` is a buffer dict (name -> (L, H, W, C) float32) or that half
        already packed, (L, H, W, 22) float32; ``reference`` (H, W, 3)."""
        group = zarr.open_group(self.path, path=_item_key(index), mode="w")  # drops leftovers
        layout = {"channels": packed_channels(),
                  "buffers": {n: [s.start, s.stop] for n, s in buffer_slices().items()}}
        for half, bufs in halves.items():
            packed = bufs if isinstance(bufs, np.ndarray) else pack_half(bufs)
            if packed.shape[-1] != PACKED_WIDTH:
                raise ValueError(f"half {half}: packed width {packed.shape[-1]} != {PACKED_WIDTH}")
            self._write_array(group, half, packed, layout)
        if reference is not None:
            self._write_array(group, "reference", reference, {"channels": ["color.R", "color.G", "color.B"]})
        group.update_attributes({**attrs, "status": COMPLETE})  # one metadata write

    @staticmethod
    def _write_array(group: zarr.Group, name: str, data: np.ndarray, attrs: dict[str, Any]) -> None:
        """One float32 array; a 4-D one is chunked per ladder rung (unsharded: zarr encodes
        and writes the chunks concurrently, 1.5x faster than one shard on a 128x128 item)."""
        data = np.ascontiguousarray(data, dtype=np.float32)
        chunks = (1, *data.shape[1:]) if data.ndim == 4 else data.shape
        group.create_array(name, data=data, chunks=chunks, compressors=_COMPRESSORS, attributes=attrs,
                           overwrite=True, config=_ARRAY_CONFIG)

    def read_item(self, index: int) -> Item:
        """Load a complete item into memory."""
        attrs = self.item_attrs(index)
        if attrs is None or attrs.get("status") != COMPLETE:
            raise StoreError(f"item {index} of {self.path!r} is missing or incomplete; re-run the dataset")
        group = zarr.open_group(self.path, path=_item_key(index), mode="r")
        halves = {h: unpack_half(np.asarray(group[h][...])) for h in ("A", "B")}
        ref = np.asarray(group["reference"][...]) if "reference" in group else None
        return Item(index=index, ladder=list(attrs["ladder"]), halves=halves, reference=ref, attrs=attrs)


__all__ = ["COMPLETE", "FEATURE_CHANNELS", "FORMAT", "LAYOUT_VERSION", "DatasetStore", "StoreError"]
