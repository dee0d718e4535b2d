"""Multi-layer OpenEXR export of one item (layout in docs/exr-channels.md).

Files written into ``out_dir`` (index zero-padded to 6 digits, spp to at least 3):

- ``item000017_A_spp004.exr`` / ``item000017_B_spp004.exr``: one half buffer at one ladder rung
  (spp = per-half samples per pixel);
- ``item000017_full_spp008.exr``: the full estimate at total spp (``Item.buffers``: mean
  (A + B) / 2, variance of that mean (var_A + var_B) / 4);
- ``item000017_reference.exr``: the reference colour (if the item has one).

Every file is scanline, ZIP-compressed, float32. One layer per buffer, channel ``layer.suffix``:
``color.R/G/B``, ``albedo.R/G/B``, ``normal.X/Y/Z``, ``depth.Z``, ``visibility.Y``, and each
``<layer>_var`` with the same suffixes (per-channel variance of the per-pixel mean). The reference
file holds only ``color.R/G/B``. Header attributes: ``item`` (int), ``half`` ('A', 'B', 'full' or
'reference'), ``spp`` (int, samples per pixel of this file's estimate) and
``scene`` (str, when the item has one). The reference file carries ``spp`` only when the item's
``attrs['reference']['spp']`` gives it. EXR sorts channels by name: readers must match by name.
"""
from __future__ import annotations

from pathlib import Path

import numpy as np
import OpenEXR

from pipeline.core.atomic import atomic_path
from pipeline.store.item import Item

#: Feature -> channel suffixes, in array channel order. ``<feature>_var`` uses the same.
CHANNEL_SUFFIXES: dict[str, tuple[str, ...]] = {
    "color": ("R", "G", "B"),
    "albedo": ("R", "G", "B"),
    "normal": ("X", "Y", "Z"),
    "depth": ("Z",),
    "visibility": ("Y",),
}

#: Custom header attributes this module writes and ``read_exr_attrs`` returns.
ATTRS = ("item", "half", "spp", "scene")
#: Largest image ``read_exr`` accepts (8192 x 8192 px, the largest render) and most channels (a
#: full file has 22): checked in the header, before any pixel is allocated.
MAX_PIXELS = 8192 * 8192
MAX_CHANNELS = 64


def _suffixes(layer: str) -> tuple[str, ...]:
    feature = layer.removesuffix("_var")
    if feature not in CHANNEL_SUFFIXES:
        raise ValueError(f"unknown EXR layer {layer!r}; known features are {list(CHANNEL_SUFFIXES)}")
    return CHANNEL_SUFFIXES[feature]


def write_exr(path: str, buffers: dict[str, np.ndarray], attrs: dict[str, int | str]) -> None:
    """Write buffers (name -> (H, W, C) array, stored as float32) to one multi-layer EXR at ``path``
    with the custom header ``attrs``, atomically."""
    channels = {}
    for layer, arr in buffers.items():
        suffixes = _suffixes(layer)
        if arr.ndim != 3 or arr.shape[-1] != len(suffixes):
            raise ValueError(f"buffer {layer!r} has shape {arr.shape}; expected (H, W, {len(suffixes)})")
        for c, suffix in enumerate(suffixes):
            channels[f"{layer}.{suffix}"] = np.ascontiguousarray(arr[..., c], dtype=np.float32)
    header = {"compression": OpenEXR.ZIP_COMPRESSION, "type": OpenEXR.scanlineimage, **attrs}
    with OpenEXR.File(header, channels) as f, atomic_path(path) as tmp:
        f.write(str(tmp))


def _header(path: str) -> dict:
    """The header of a single-part flat EXR whose size and channels pass the caps (ValueError
    naming what is wrong otherwise); reads no pixels."""
    try:
        with OpenEXR.File(str(path), header_only=True) as f:
            parts, header = len(f.parts), dict(f.header())
    except (RuntimeError, ValueError, IndexError) as exc:  # what OpenEXR raises for a file it cannot parse
        raise ValueError(f"{path}: not an OpenEXR file ({exc})") from None
    if parts != 1 or header.get("type") not in (OpenEXR.scanlineimage, OpenEXR.tiledimage):
        raise ValueError(f"{path}: a {parts}-part {header.get('type')} file; expected one flat scanline or tiled part")
    (x0, y0), (x1, y1) = (np.asarray(v, dtype=np.int64) for v in header["dataWindow"])
    width, height = x1 - x0 + 1, y1 - y0 + 1
    if width < 1 or height < 1 or width * height > MAX_PIXELS:
        raise ValueError(f"{path}: data window {width} x {height} px is outside 1 .. {MAX_PIXELS} px")
    channels = header["channels"]
    if not 1 <= len(channels) <= MAX_CHANNELS:
        raise ValueError(f"{path}: {len(channels)} channels; expected 1 .. {MAX_CHANNELS}")
    sub = [c.name for c in channels if (c.xSampling, c.ySampling) != (1, 1)]
    if sub:
        raise ValueError(f"{path}: channels {sub} are subsampled; expected full resolution")
    return header


#: Channel sets of an EXR without layer names (any renderer's RGB(A) output), in layer order.
BARE_CHANNELS = (("R", "G", "B"), ("X", "Y", "Z"))


def read_exr(path: str, bare_layer: str | None = None) -> dict[str, np.ndarray]:
    """Read a file written by ``write_exr``: layer name -> (H, W, C) float32, channels in
    ``CHANNEL_SUFFIXES`` order. With ``bare_layer`` (a three-channel layer, e.g. 'albedo'), a plain
    R, G, B(, A) or X, Y, Z image, as any renderer writes one, is read as that layer (alpha
    dropped). The header is checked first (``MAX_PIXELS``, ``MAX_CHANNELS``, one flat part); any
    malformed file is a ValueError naming the path."""
    _header(path)
    try:
        with OpenEXR.File(str(path), separate_channels=True) as f:
            pixels = {name: ch.pixels for name, ch in f.channels().items()}
    except (RuntimeError, ValueError, IndexError) as exc:
        raise ValueError(f"{path}: its pixels cannot be read (truncated or corrupt? {exc})") from None
    layers: dict[str, dict[str, np.ndarray]] = {}
    for name, px in pixels.items():
        layer, _, suffix = name.rpartition(".")
        layers.setdefault(layer, {})[suffix] = px
    if "" in layers and bare_layer is not None:
        bare = layers.pop("")
        order = next((c for c in BARE_CHANNELS if set(c) <= set(bare)), None)
        if order is None:
            raise ValueError(f"{path}: channels {sorted(bare)} without layer names; expected R, G, B (A optional) "
                             f"for the {bare_layer} layer")
        layers[bare_layer] = dict(zip(_suffixes(bare_layer), (bare[c] for c in order)))
    out = {}
    for layer, chans in layers.items():
        suffixes = _suffixes(layer)
        if set(chans) != set(suffixes):
            raise ValueError(f"{path}: layer {layer!r} has channels {sorted(chans)}; expected {list(suffixes)}")
        out[layer] = np.stack([chans[s] for s in suffixes], axis=-1).astype(np.float32, copy=False)
    return out


def read_exr_attrs(path: str) -> dict[str, int | str]:
    """The custom header attributes (``ATTRS``) present in the EXR at ``path``, each of the type
    ``write_exr`` gives it (others are dropped)."""
    header = _header(path)
    kinds = {"item": int, "half": str, "spp": int, "scene": str}
    return {k: header[k] for k in ATTRS if isinstance(header.get(k), kinds[k])}


def _name(index: int, tag: str) -> str:
    return f"item{index:06d}_{tag}.exr"


def write_item_exr(item: Item, out_dir: str) -> list[str]:
    """Write every half buffer, every full estimate and the reference of ``item`` into
    ``out_dir`` (created if needed). Returns the paths: halves A then B by rung, full by total
    spp, then the reference."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    base: dict[str, int | str] = {"item": item.index}
    if "scene" in item.attrs:
        base["scene"] = str(item.attrs["scene"])
    jobs = [
        (_name(item.index, f"{h}_spp{s:03d}"), item.half(h, s), {**base, "half": h, "spp": s})
        for h in ("A", "B")
        for s in item.ladder
    ]
    jobs += [
        (_name(item.index, f"full_spp{s:03d}"), item.buffers(s), {**base, "half": "full", "spp": s})
        for s in item.total_spps
    ]
    if item.reference is not None:
        ref_attrs: dict[str, int | str] = {**base, "half": "reference"}
        if "spp" in item.attrs.get("reference", {}):
            ref_attrs["spp"] = int(item.attrs["reference"]["spp"])
        jobs.append((_name(item.index, "reference"), {"color": item.reference}, ref_attrs))
    paths = []
    for name, buffers, attrs in jobs:
        write_exr(str(out / name), buffers, attrs)
        paths.append(str(out / name))
    return paths
