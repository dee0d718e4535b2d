"""Whether a stored item can be trusted: its attributes have the types readers rely on, and every
array matches the shape and CRC-32C checksum recorded when it was written.

Checksums cover the decoded float32 bytes (C order) of each whole array, so they catch anything a
reader would see differently from what the writer wrote: a flipped byte, a truncated, deleted or
swapped chunk (zarr would serve its fill value), a changed dtype or shape in the metadata.
"""
from __future__ import annotations

from typing import Literal

import google_crc32c
import numpy as np
from pydantic import BaseModel, ConfigDict, Field, ValidationError

from pipeline.store.item import PACKED_WIDTH

#: Arrays every complete item has; ``reference`` is optional.
HALVES = ("A", "B")


class ArrayChecksum(BaseModel):
    """Shape and CRC-32C of the decoded float32 bytes of one array."""

    model_config = ConfigDict(extra="forbid")
    shape: list[int] = Field(min_length=3, max_length=4)
    crc32c: int = Field(ge=0, lt=2**32)


class _Open(BaseModel):
    model_config = ConfigDict(extra="allow")


class _ReferenceAttrs(_Open):
    kind: str
    spp: int | None = Field(None, ge=1)


class _PruningAttrs(_Open):
    attempts: int = Field(ge=1)
    rejections: dict[str, int] = {}


class ItemAttrs(_Open):
    """The item attributes readers use (docs/dataset-format.md), with their types; other keys
    (perturbation, seeds, ...) pass as they are."""

    status: Literal["complete"]
    index: int = Field(ge=0)
    fingerprint: str
    split: Literal["train", "validation", "test"]
    ladder: list[int] = Field(min_length=1)
    checksums: dict[str, ArrayChecksum]
    scene: str | None = None
    variant: str | None = None
    reference: _ReferenceAttrs | None = None
    pruning: _PruningAttrs | None = None
    nonfinite: dict[str, int] = {}
    timings_s: dict[str, float] = {}


def checksum(data: np.ndarray) -> dict:
    """``ArrayChecksum`` fields of a C-contiguous float32 array."""
    return {"shape": list(data.shape), "crc32c": int(google_crc32c.value(memoryview(data).cast("B")))}


def array_problem(name: str, data: np.ndarray, recorded: ArrayChecksum) -> str | None:
    """Why ``data`` (as read) differs from what was written, or None when it matches."""
    if data.dtype != np.float32:
        return f"array {name}: dtype {data.dtype}, written as float32"
    if list(data.shape) != recorded.shape:
        return f"array {name}: shape {list(data.shape)}, written as {recorded.shape}"
    if checksum(np.ascontiguousarray(data))["crc32c"] != recorded.crc32c:
        return f"array {name}: checksum mismatch (a chunk is corrupted, truncated or missing)"
    return None


def check_attrs(attrs: dict, index: int, fingerprint: str | None) -> tuple[ItemAttrs | None, str | None]:
    """(the validated attributes, None), or (None, why an item marked complete cannot be trusted)."""
    try:
        parsed = ItemAttrs.model_validate(attrs)
    except ValidationError as exc:
        first = exc.errors()[0]
        loc = ".".join(str(x) for x in first["loc"])
        return None, f"attribute {loc}: {first['msg']} (got {first.get('input')!r:.80})"
    if parsed.index != index:
        return None, f"attribute index is {parsed.index}, the item's key says {index}"
    if fingerprint is not None and parsed.fingerprint != fingerprint:
        return None, f"made with other render settings (fingerprint {parsed.fingerprint}, the store's is {fingerprint})"
    if any(s < 1 for s in parsed.ladder) or any(b <= a for a, b in zip(parsed.ladder, parsed.ladder[1:])):
        return None, f"attribute ladder {parsed.ladder} is not strictly increasing positive spp"
    missing = [h for h in HALVES if h not in parsed.checksums]
    if missing:
        return None, f"no checksum of array(s) {', '.join(missing)}"
    a, b = (parsed.checksums[h].shape for h in HALVES)
    if a != b or len(a) != 4 or a[0] != len(parsed.ladder) or a[3] != PACKED_WIDTH:
        return None, (f"half shapes {a} and {b} do not fit the ladder ({len(parsed.ladder)} rungs) and "
                      f"{PACKED_WIDTH} channels")
    ref = parsed.checksums.get("reference")
    if ref is not None and ref.shape != [a[1], a[2], 3]:
        return None, f"reference shape {ref.shape} does not fit the halves' {a[1]}x{a[2]} pixels"
    return parsed, None
