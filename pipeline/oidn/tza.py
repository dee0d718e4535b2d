"""OIDN's tensor archive (TZA), the format of its weight files and of the blobs built into
``libOpenImageDenoise_core``.

Layout (little endian): uint16 magic 0x41D7, uint8 major 2, uint8 minor 0, uint64 offset of the
table (from the blob's start); each tensor's data, 64-byte aligned; the table, 64-byte aligned:
uint32 count, then per tensor uint16 name length + UTF-8 name, uint8 ndims, uint32 shape[ndims],
the layout (one char per dimension: ``oihw`` for conv weights, ``x`` for biases), the dtype
char (``h`` fp16, ``f`` fp32) and uint64 data offset. A blob ends where its table ends.
"""
from __future__ import annotations

import struct

import numpy as np

MAGIC = 0x41D7
VERSION = (2, 0)
ALIGNMENT = 64
_HEADER = struct.Struct("<HBBQ")
_DTYPES = {"h": np.dtype("<f2"), "f": np.dtype("<f4")}
_LAYOUTS = {4: "oihw", 1: "x"}


class TZAError(ValueError):
    """A byte string that is not a TZA archive this module reads."""


def _table(data: bytes, start: int = 0) -> tuple[list[tuple[str, tuple[int, ...], str, int]], int]:
    """(name, shape, dtype char, data offset) per tensor and the blob's length, for the blob at
    ``start`` of ``data``."""
    try:
        magic, major, _minor, offset = _HEADER.unpack_from(data, start)
        if magic != MAGIC or major != VERSION[0]:
            raise TZAError(f"not a TZA v2 archive (magic {magic:#x}, version {major}); expected magic "
                           f"{MAGIC:#x}, version 2")
        pos = start + offset
        (count,) = struct.unpack_from("<I", data, pos)
        pos += 4
        entries = []
        for _ in range(count):
            (length,) = struct.unpack_from("<H", data, pos)
            name = bytes(data[pos + 2:pos + 2 + length]).decode()
            pos += 2 + length
            ndims = data[pos]
            shape = struct.unpack_from(f"<{ndims}I", data, pos + 1)
            pos += 1 + 4 * ndims
            layout, dtype = bytes(data[pos:pos + ndims]).decode(), chr(data[pos + ndims])
            (tensor_offset,) = struct.unpack_from("<Q", data, pos + ndims + 1)
            pos += ndims + 9
            if dtype not in _DTYPES or _LAYOUTS.get(ndims) != layout:
                raise TZAError(f"tensor {name!r}: dtype {dtype!r} / layout {layout!r} unsupported (h or f; oihw or x)")
            entries.append((name, tuple(shape), dtype, tensor_offset))
    except (struct.error, IndexError, UnicodeDecodeError) as exc:
        raise TZAError(f"truncated or corrupted TZA archive: {exc}") from None
    return entries, pos - start


def blob_length(data: bytes, start: int = 0) -> int:
    """Length in bytes of the TZA blob that begins at ``start`` of ``data`` (raises TZAError if none)."""
    return _table(data, start)[1]


def read_tza(data: bytes) -> dict[str, np.ndarray]:
    """Tensors of a TZA archive by name, in archive order, as read-only copies in their stored
    dtype (float16 or float32): conv weights (O, I, 3, 3), biases (O,)."""
    entries, _ = _table(data)
    out = {}
    for name, shape, dtype, offset in entries:
        size = int(np.prod(shape)) * _DTYPES[dtype].itemsize
        if offset + size > len(data):
            raise TZAError(f"tensor {name!r} runs past the end of the archive ({offset + size} > {len(data)} bytes)")
        out[name] = np.frombuffer(data, _DTYPES[dtype], int(np.prod(shape)), offset).reshape(shape).copy()
    return out


def _pad(buf: bytearray) -> None:
    buf.extend(b"\0" * (-len(buf) % ALIGNMENT))


def write_tza(tensors: dict[str, np.ndarray]) -> bytes:
    """A TZA v2 archive of ``tensors`` (name -> 4-d conv weight, layout oihw, or 1-d bias, layout
    x), each stored as fp16 like OIDN's own weights; data and table 64-byte aligned, as OIDN's
    ``training/tza.py`` writes them."""
    buf = bytearray(_HEADER.pack(MAGIC, *VERSION, 0))
    table = []
    for name, tensor in tensors.items():
        if tensor.ndim not in _LAYOUTS:
            raise TZAError(f"tensor {name!r} has {tensor.ndim} dimensions; a TZA weight is 4-d (oihw) or 1-d (x)")
        if not np.isfinite(tensor).all() or np.abs(tensor).max(initial=0) > np.finfo(np.float16).max:
            raise TZAError(f"tensor {name!r} holds non-finite values or values beyond fp16's range (65504)")
        _pad(buf)
        table.append((name, tensor.shape, len(buf)))
        buf.extend(np.ascontiguousarray(tensor, dtype="<f2").tobytes())
    _pad(buf)
    offset = len(buf)
    buf.extend(struct.pack("<I", len(table)))
    for name, shape, data_offset in table:
        encoded = name.encode()
        buf.extend(struct.pack(f"<H{len(encoded)}sB{len(shape)}I", len(encoded), encoded, len(shape), *shape))
        buf.extend(_LAYOUTS[len(shape)].encode() + b"h" + struct.pack("<Q", data_offset))
    buf[4:12] = struct.pack("<Q", offset)
    return bytes(buf)
