"""Zarr v3 layout of a dataset store (documented in docs/dataset-format.md).

    dataset.zarr/                 attrs: format, layout_version, fingerprint (of the render
                                         settings), render, ladder, resolution, variant,
                                         versions, spaces, scenes, dataset
      items/000017/               attrs: index, split, scene, space, space_fingerprint,
                                         local_index, perturbation, pruning, stage, ladder,
                                         seeds, reference, nonfinite, timings_s, variant,
                                         fingerprint, checksums, status ("complete" is
                                         written last)
        A (L, H, W, 22)           float32 packed half: every buffer's channels, in
                                  ``buffer_names()`` order (attrs: channels, buffers)
        B (L, H, W, 22)
        reference (H, W, 3)       float32

Every item is its own group of three arrays (the halves chunked per rung): one writer owns an
item whole, so concurrent workers never touch the same storage object. Readers only see items whose
``status`` is ``complete`` and refuse one whose arrays fail their checksums; re-writing an item
first deletes whatever a dead writer left. The store never writes into a directory it cannot
prove is its own (``create``).
"""
from __future__ import annotations

import logging
import re
from typing import Any

import numpy as np
import zarr
from zarr.codecs import BloscCodec, Crc32cCodec

from pipeline.store.item import (
    PACKED_WIDTH,
    Item,
    buffer_slices,
    pack_half,
    packed_channels,
    unpack_half,
)
from pipeline.store.location import Location, MetadataError
from pipeline.store.verify import ItemAttrs, array_problem, check_attrs, checksum

FORMAT = "mcdp-dataset/1"
#: 2: one packed (L, H, W, 22) array per half (1 had one array per buffer).
LAYOUT_VERSION = 2
COMPLETE = "complete"
#: ``verify_item`` reasons that are not faults: an item not (yet) written whole.
ABSENT = "absent"
INCOMPLETE = "incomplete (no status 'complete': its writer died or is still writing)"
#: Faults no writer leaves: it writes the group's zarr.json, with ``index`` and ``fingerprint``,
#: before anything else.
NO_METADATA = "its zarr.json is missing (its arrays have no group metadata)"
NO_ATTRIBUTES = "it has no attributes (not even the index and fingerprint its writer records first)"
#: Measured on a 128x128 item (docs/dataset-format.md): lz4 without shuffle compresses the packed
#: halves 1.84x (byte shuffle: 1.61x, and 15% more encode CPU); zstd-1 2.3x at twice the CPU.
#: Then a CRC-32C of each encoded chunk, which zarr checks on every read (plain zarr too): a
#: changed byte anywhere in a chunk is an error, never different values.
_COMPRESSORS = (BloscCodec(cname="lz4", clevel=5, shuffle="noshuffle"), Crc32cCodec())
#: Chunks are written even when they hold only the fill value: skips zarr's scan of every chunk
#: for that (about a third of a half's write time); a reader sees the same values either way.
_ARRAY_CONFIG = {"write_empty_chunks": True}
_ITEM_NAME = re.compile(r"\d{6,}")
_RERUN = "a re-run of the dataset (`mcdp run CONFIG` or `python -m pipeline.dataset CONFIG STORE`)"
log = logging.getLogger(__name__)


class StoreError(RuntimeError):
    """A store that cannot be used as asked (missing, wrong format, different spec, bad item)."""


def _item_key(index: int) -> str:
    return f"items/{index:06d}"


def _listing(names: list[str], limit: int = 8) -> str:
    return ", ".join(names[:limit]) + (f" and {len(names) - limit} more" if len(names) > limit else "")


def _prove_own(loc: Location, entries: list[str], fingerprint: str) -> None:
    """Return when the directory at ``loc``, which has no readable root metadata, is a store of
    this format made with ``fingerprint`` (only ``items/`` and maybe a broken ``zarr.json``, and
    items that carry that fingerprint and no other); else StoreError naming the path and the fix."""
    fix = "refusing to write there: give another store path, or remove it yourself if it is disposable"
    if "items" not in entries or set(entries) - {"items", "zarr.json"}:
        raise StoreError(f"{loc.path!r} exists and is not an mcdp dataset store (no zarr.json with format "
                         f"{FORMAT!r}; it holds {_listing(entries)}); {fix}")
    found: dict[str, int] = {}
    for name in loc.entries("items") or []:
        if not _ITEM_NAME.fullmatch(name):
            continue
        try:
            fp = (loc.group_attrs(f"items/{name}") or {}).get("fingerprint")
        except MetadataError:
            continue
        if fp is not None:
            found[str(fp)] = found.get(str(fp), 0) + 1
    others = {fp: n for fp, n in found.items() if fp != fingerprint}
    if not found.get(fingerprint) or others:
        why = (f"its items were made with fingerprint(s) {sorted(others)}, this dataset's is {fingerprint}"
               if others else "none of its items says which dataset it belongs to")
        raise StoreError(f"{loc.path!r} has items but no root metadata, and {why}; {fix}")
    log.warning("%s: root metadata missing; repaired from its %d items", loc.path, found[fingerprint])


class DatasetStore:
    """A dataset store at ``path`` (a local path or any URL zarr accepts)."""

    def __init__(self, path: str):
        self.path = str(path)
        self._loc = Location(self.path)
        try:
            root_attrs = self._loc.group_attrs("")
        except MetadataError as exc:
            raise StoreError(f"{self.path!r} has unreadable root metadata ({exc}); if it is a dataset store, "
                             f"{_RERUN} repairs it from its items") from None
        if root_attrs is None:
            entries = self._loc.entries()
            if not entries:
                raise StoreError(f"no dataset store at {self.path!r}; run `mcdp run CONFIG` to create one")
            hint = (f"it has items but no root metadata (zarr.json): {_RERUN} repairs it from them"
                    if entries == ["items"] else f"it holds {_listing(entries)}")
            raise StoreError(f"{self.path!r} is not an mcdp dataset store ({hint})")
        if root_attrs.get("format") != FORMAT:
            raise StoreError(f"{self.path!r} is not an mcdp dataset store (attrs.format != {FORMAT!r})")
        if root_attrs.get("layout_version", 1) != LAYOUT_VERSION:
            raise StoreError(f"{self.path!r} has item layout {root_attrs.get('layout_version', 1)}, this code reads "
                             f"layout {LAYOUT_VERSION} (docs/dataset-format.md, Compatibility); re-render it into a "
                             "new store path: `python -m pipeline.dataset CONFIG NEW_STORE` (or `mcdp run CONFIG "
                             "--until dataset` after moving it away)")
        self._root = zarr.open_group(self.path, mode="r+")
        self._fingerprint = root_attrs.get("fingerprint")

    @classmethod
    def create(cls, path: str, attrs: dict[str, Any]) -> DatasetStore:
        """Create the store with dataset ``attrs`` (must hold a ``fingerprint``), or open an
        existing one made from the same fingerprint; a different one is an error. Writes only
        where nothing is, into an empty directory, or into a store of this format: a directory
        holding anything else is refused, and a store that lost its root metadata is repaired
        from its items (when they carry ``attrs['fingerprint']``), never wiped."""
        loc = Location(str(path))
        try:
            root_attrs = loc.group_attrs("")
        except MetadataError:
            root_attrs = None  # unreadable: repaired below if the items prove the store is ours
        if root_attrs is None:
            entries = loc.entries()
            if entries is None and loc.exists():
                raise StoreError(f"{str(path)!r} is a file, not a dataset store; give another store path")
            if entries:
                _prove_own(loc, entries, attrs["fingerprint"])
                if "zarr.json" in entries:
                    loc.remove("zarr.json")
            zarr.open_group(str(path), mode="a", attributes={"format": FORMAT, "layout_version": LAYOUT_VERSION,
                                                             **attrs})  # mode "a" never deletes
        elif root_attrs.get("format") != FORMAT:
            raise StoreError(f"{str(path)!r} is a zarr group but not an mcdp dataset store (attrs.format is "
                             f"{root_attrs.get('format')!r}, not {FORMAT!r}); give another store path")
        elif root_attrs.get("fingerprint") != attrs["fingerprint"]:
            raise StoreError(
                f"store {str(path)!r} was made from a different spec/render settings "
                f"(fingerprint {root_attrs.get('fingerprint')} != {attrs['fingerprint']}); "
                "use another path or delete it")
        store = cls(path)
        try:
            items_found = loc.group_attrs("items") is not None
        except MetadataError:  # items/zarr.json of a store proven ours: rewritten
            loc.remove("items/zarr.json")
            items_found = False
        if not items_found:
            store._root.require_group("items")  # writes items/zarr.json only; its items stay
        return store

    @property
    def attrs(self) -> dict[str, Any]:
        return dict(self._root.attrs)

    def update_attrs(self, attrs: dict[str, Any]) -> None:
        """Merge ``attrs`` into the root attributes (one metadata write; the dataset layer records
        the space list there when spaces are appended)."""
        self._root.update_attributes(attrs)

    def item_indices(self) -> list[int]:
        """Indices of every item group present, complete or not (names under ``items/`` that are
        not item keys are ignored)."""
        names = self._loc.entries("items") or []
        return sorted(int(n) for n in names if _ITEM_NAME.fullmatch(n) and _item_key(int(n)) == f"items/{n}")

    def item_attrs(self, index: int) -> dict[str, Any] | None:
        """The item's attributes as stored (not validated), or None when absent or unreadable."""
        try:
            return self._loc.group_attrs(_item_key(index))
        except MetadataError:
            return None

    def verify_item(self, index: int, deep: bool = True) -> str | None:
        """None when item ``index`` is complete and sound, else why not: ``ABSENT``,
        ``INCOMPLETE`` or a fault (missing or unreadable metadata, no attributes at all,
        attributes of the wrong type, and with ``deep`` an array missing or differing from its
        recorded shape and checksum; deep reads every array)."""
        return self._check(index, deep)[2]

    def _check(self, index: int, deep: bool) -> tuple[dict | None, ItemAttrs | None, str | None]:
        """(stored attributes, validated attributes, problem or None)."""
        try:
            attrs = self._loc.group_attrs(_item_key(index))
        except MetadataError as exc:
            return None, None, f"metadata unreadable: {exc}"
        if attrs is None:
            if self._loc.entries(_item_key(index)):
                return None, None, NO_METADATA
            return None, None, ABSENT
        if attrs.get("status") != COMPLETE:
            if not {"index", "fingerprint"} & set(attrs):
                return attrs, None, NO_ATTRIBUTES
            return attrs, None, INCOMPLETE
        parsed, problem = check_attrs(attrs, index, self._fingerprint)
        if problem is None and deep:
            problem = self._load_arrays(index, parsed)[1]
        return attrs, parsed, problem

    def is_complete(self, index: int) -> bool:
        """Complete and sound: its arrays match their checksums (reads them)."""
        return self.verify_item(index) is None

    def complete_items(self, split: str | None = None) -> list[int]:
        """Items marked complete whose attributes are sound (arrays are checked when read),
        optionally only those of ``split`` ('train', 'validation' or 'test')."""
        out = []
        for i in self.item_indices():
            _, parsed, problem = self._check(i, deep=False)
            if problem is None and (split is None or parsed.split == split):
                out.append(i)
        return out

    def bad_items(self) -> dict[int, str]:
        """Index -> reason of every item with unreadable metadata, or marked complete but failing
        ``verify_item`` (reads every complete item's arrays); a re-run should re-render these."""
        out = {}
        for i in self.item_indices():
            problem = self.verify_item(i)
            if problem not in (None, ABSENT, INCOMPLETE):
                out[i] = problem
        return out

    def store_problems(self) -> list[str]:
        """Faults of the store outside its items (a re-run of the dataset repairs them)."""
        try:
            if self._loc.group_attrs("items") is None:
                return ["items/zarr.json is missing (plain zarr sees no items)"]
        except MetadataError as exc:
            return [f"items/zarr.json is unreadable ({exc})"]
        return []

    def stray_entries(self) -> list[str]:
        """Names under ``items/`` that are not items: ignored, and never deleted (not ours)."""
        return [n for n in self._loc.entries("items") or [] if n != "zarr.json" and not _ITEM_NAME.fullmatch(n)]

    def write_item(self, index: int, halves: dict[str, dict[str, np.ndarray] | np.ndarray],
                   reference: np.ndarray | None, attrs: dict[str, Any]) -> None:
        """Write one item whole: arrays first, then attrs (with ``index``, the store's
        ``fingerprint``, every array's ``checksums`` and ``status: complete``).
        ``halves['A'|'B']`` is a buffer dict (name -> (L, H, W, C) float32) or that half
        already packed, (L, H, W, 22) float32; ``reference`` (H, W, 3)."""
        own = {"index": index, "fingerprint": self._fingerprint}
        group = zarr.open_group(self.path, path=_item_key(index), mode="w", attributes=own)  # drops leftovers
        layout = {"channels": packed_channels(),
                  "buffers": {n: [s.start, s.stop] for n, s in buffer_slices().items()}}
        sums = {}
        for half, bufs in halves.items():
            packed = bufs if isinstance(bufs, np.ndarray) else pack_half(bufs)
            if packed.shape[-1] != PACKED_WIDTH:
                raise ValueError(f"half {half}: packed width {packed.shape[-1]} != {PACKED_WIDTH}")
            sums[half] = self._write_array(group, half, packed, layout)
        if reference is not None:
            sums["reference"] = self._write_array(group, "reference", reference,
                                                  {"channels": ["color.R", "color.G", "color.B"]})
        group.update_attributes({**attrs, **own, "checksums": sums, "status": COMPLETE})  # one metadata write

    @staticmethod
    def _write_array(group: zarr.Group, name: str, data: np.ndarray, attrs: dict[str, Any]) -> dict:
        """One float32 array, returning its checksum; a 4-D one is chunked per ladder rung
        (unsharded: zarr encodes and writes the chunks concurrently, 1.5x faster than one shard
        on a 128x128 item)."""
        data = np.ascontiguousarray(data, dtype=np.float32)
        chunks = (1, *data.shape[1:]) if data.ndim == 4 else data.shape
        group.create_array(name, data=data, chunks=chunks, compressors=_COMPRESSORS, attributes=attrs,
                           overwrite=True, config=_ARRAY_CONFIG)
        return checksum(data)

    def _load_arrays(self, index: int, attrs: ItemAttrs) -> tuple[dict[str, np.ndarray], str | None]:
        """(every recorded array of the item, None), or ({}, why one cannot be trusted)."""
        try:
            group = zarr.open_group(self.path, path=_item_key(index), mode="r")
        except Exception as exc:  # noqa: BLE001 - unreadable group metadata is a fault of the item
            return {}, f"group metadata cannot be read ({type(exc).__name__}: {str(exc)[:200]})"
        out = {}
        for name, recorded in attrs.checksums.items():
            try:
                array = group.get(name)
                if not isinstance(array, zarr.Array):
                    return {}, f"array {name} is missing"
                if array.dtype != np.float32 or list(array.shape) != recorded.shape:
                    return {}, (f"array {name}: its metadata says {array.dtype} {list(array.shape)}, "
                                f"it was written as float32 {recorded.shape}")
                out[name] = np.asarray(array[...])
            except Exception as exc:  # noqa: BLE001 - any failure to decode stored bytes is corruption
                return {}, f"array {name} cannot be decoded ({type(exc).__name__}: {str(exc)[:200]})"
            problem = array_problem(name, out[name], recorded)
            if problem:
                return {}, problem
        return out, None

    def read_item(self, index: int) -> Item:
        """Load a complete item into memory after verifying it; StoreError naming the item when
        it is incomplete or fails verification."""
        attrs, parsed, problem = self._check(index, deep=False)
        arrays: dict[str, np.ndarray] = {}
        if problem is None:
            arrays, problem = self._load_arrays(index, parsed)
        if problem in (ABSENT, INCOMPLETE):
            raise StoreError(f"item {index} of {self.path!r} is missing or incomplete; re-run the dataset")
        if problem is not None:
            raise StoreError(f"item {index} of {self.path!r} fails verification: {problem}; {_RERUN} re-renders it")
        return Item(index=index, ladder=list(parsed.ladder), halves={h: unpack_half(arrays[h]) for h in ("A", "B")},
                    reference=arrays.get("reference"), attrs=attrs)


__all__ = ["ABSENT", "COMPLETE", "FORMAT", "INCOMPLETE", "LAYOUT_VERSION", "DatasetStore", "StoreError"]

