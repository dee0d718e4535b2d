"""The trained networks inside the installed OIDN library, found and named at run time.

``libOpenImageDenoise_core.so*`` (beside the library ``pyoidn`` loads; never copied into this
repository) embeds OIDN's weight files as TZA blobs without their names. Each blob is found by
its TZA header, sized by its table, and named by

1. shape: input channels and U-Net size (``network.size_of``) narrow it to a few candidates;
2. output: the stock filter whose settings select the network (``schemas.oidn.OidnNetwork``:
   inputs, hdr, cleanAux, quality) runs on a fixed probe image, and so does each candidate blob as user
   weights; the candidate whose output equals the stock output bit for bit is that network.

The identification is deterministic for a given library file, so it is cached as JSON (name ->
offset, length) under ``$MCDP_OIDN_CACHE`` (default ``$XDG_CACHE_HOME/mcdp/oidn``, i.e.
``~/.cache/mcdp/oidn``), keyed by the library's SHA-256. The two RTLightmap networks in the
library are not named (a different filter). OIDN's weights are Apache-2.0: anything derived from
them ships with ``NOTICE`` (``docs/oidn.md``).
"""
from __future__ import annotations

import hashlib
import json
import os
from functools import cache
from pathlib import Path

import numpy as np

from pipeline.core.atomic import write_text
from pipeline.oidn.network import size_of
from pipeline.oidn.runtime import library_dir, run_filter
from pipeline.oidn.transfer import NORMAL, PU, SRGB, Transfer
from pipeline.oidn.tza import TZAError, blob_length, read_tza
from schemas.oidn import COLOR_SETS, OIDN_NETWORKS, OidnNetwork

_MAGIC = b"\xd7\x41\x02"
#: Every network the installed OIDN library ships, by its weight file's name (``schemas.oidn``).
NETWORKS: dict[str, OidnNetwork] = OIDN_NETWORKS


def transfer_of(spec: OidnNetwork) -> Transfer:
    """How ``spec``'s main input is processed (HDR colour: PU; LDR colour, albedo: sRGB; normal: linear)."""
    if spec.inputs == "prefilter_normal":
        return NORMAL
    return PU if spec.hdr else SRGB


def filter_flags(spec: OidnNetwork) -> dict[str, bool]:
    """The RT filter's bool settings that select ``spec`` (with its ``quality``)."""
    if spec.inputs not in COLOR_SETS:
        return {}
    return {"hdr": spec.hdr, "cleanAux": spec.clean_aux}


def core_library() -> Path:
    """``libOpenImageDenoise_core.so*`` of the OIDN that pyoidn loads (the largest such file)."""
    found = sorted(library_dir().glob("libOpenImageDenoise_core.so*"), key=lambda p: p.stat().st_size)
    if not found:
        raise FileNotFoundError(f"no libOpenImageDenoise_core.so* in {library_dir()}: reinstall pyoidn")
    return found[-1]


def find_blobs(data: bytes) -> list[tuple[int, int]]:
    """(offset, length) of every TZA v2 blob in ``data`` (a library's bytes)."""
    blobs, start = [], data.find(_MAGIC)
    while start >= 0:
        try:
            length = blob_length(data, start)
        except TZAError:
            start = data.find(_MAGIC, start + 1)
            continue
        blobs.append((start, length))
        start = data.find(_MAGIC, start + length)
    return blobs


def probe_images(height: int = 40, width: int = 56) -> dict[str, np.ndarray]:
    """Fixed (H, W, 3) float32 probe inputs: noisy HDR colour with a bright spot, albedo in
    [0, 1] and unit normals, all spatially varying so that distinct networks give distinct outputs."""
    rng = np.random.default_rng(22)
    y, x = np.mgrid[0:height, 0:width].astype(np.float32) / max(height, width)
    base = np.stack([x, y, 1 - x * y], -1)
    color = base * (1 + 3 * np.exp(-40 * ((x - 0.6) ** 2 + (y - 0.3) ** 2)))[..., None]
    color = color * rng.exponential(1.0, color.shape)
    normal = np.stack([x - 0.5, y - 0.5, np.ones_like(x)], -1) + 0.2 * rng.standard_normal(base.shape)
    normal /= np.linalg.norm(normal, axis=-1, keepdims=True)
    albedo = np.clip(0.3 + 0.6 * base + 0.1 * rng.standard_normal(base.shape), 0, 1)
    return {k: v.astype(np.float32) for k, v in (("color", color), ("albedo", albedo), ("normal", normal))}


def _identify(data: bytes) -> dict[str, tuple[int, int]]:
    """Name -> (offset, length) of each ``NETWORKS`` blob in library bytes ``data`` (see the module doc)."""
    shapes = {blob: size_of(read_tza(data[blob[0]:sum(blob)])) for blob in find_blobs(data)}
    probe, found = probe_images(), {}
    for spec in NETWORKS.values():
        images = {slot: probe[slot] for slot in spec.buffers}
        flags = filter_flags(spec)
        stock = run_filter(images, spec.quality, 1, **flags)
        matches = [blob for blob, shape in shapes.items() if shape == (spec.in_channels, spec.size)
                   and np.array_equal(run_filter(images, spec.quality, 1, data[blob[0]:sum(blob)], **flags), stock)]
        if len(matches) != 1:
            raise RuntimeError(f"OIDN network {spec.name}: {len(matches)} blobs of the library reproduce the stock "
                               "filter's output (expected 1); this OIDN build differs from the one pipeline.oidn knows")
        found[spec.name] = matches[0]
    return found


def _cache_dir() -> Path:
    if os.environ.get("MCDP_OIDN_CACHE"):
        return Path(os.environ["MCDP_OIDN_CACHE"])
    return Path(os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache") / "mcdp" / "oidn"


@cache
def _library() -> tuple[bytes, dict[str, tuple[int, int]]]:
    """The core library's bytes and its identified blobs (cached on disk and in the process)."""
    path = core_library()
    data = path.read_bytes()
    cached = _cache_dir() / f"networks-{hashlib.sha256(data).hexdigest()[:16]}.json"
    if cached.exists():
        return data, {k: tuple(v) for k, v in json.loads(cached.read_text())["networks"].items()}
    found = _identify(data)
    cached.parent.mkdir(parents=True, exist_ok=True)
    write_text(cached, json.dumps({"library": str(path), "networks": found}, indent=1))
    return data, found


def stock_blob(name: str) -> bytes:
    """The TZA bytes of OIDN's network ``name`` (a ``NETWORKS`` key), read from the installed library."""
    if name not in NETWORKS:
        raise KeyError(f"unknown OIDN network {name!r}; choose one of {', '.join(NETWORKS)}")
    data, found = _library()
    offset, length = found[name]
    return data[offset:offset + length]


def stock_weights(name: str) -> dict[str, np.ndarray]:
    """OIDN's weights of network ``name`` (a ``NETWORKS`` key): OIDN tensor name -> fp16 array."""
    return read_tza(stock_blob(name))
