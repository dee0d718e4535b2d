"""Denoise a whole store with a trained model: one EXR per item and total spp (the noisy inputs
and references of the same items come from ``mcdp export``)."""
from __future__ import annotations

import json
import time
from collections.abc import Callable
from pathlib import Path

from pipeline.core import atomic
from pipeline.export.exr import write_exr
from pipeline.store import DatasetStore
from pipeline.train.checkpoint import load_denoiser


def denoise_store(model_path: str, store_path: str, out_dir: str, *, split: str | None = "validation",
                  spps: list[int] | None = None, device: str = "cpu",
                  on_item: Callable[[int, int], None] | None = None) -> str:
    """Denoise every complete item of ``split`` (None: all) at each total spp in ``spps``
    (default: every spp the item offers). Writes ``out_dir/item{index:06d}_spp{spp:04d}.exr`` with layer
    ``color`` (denoised, (H, W, 3) float32 linear HDR; header ``item``, ``spp``), and
    ``out_dir/denoised.json`` (files, seconds per image); returns the JSON's path. Files are
    written whole or not at all; an existing output is kept (resumes).
    ``on_item(done, total)`` is called after each item."""
    denoiser = load_denoiser(model_path, device)
    store = DatasetStore(store_path)
    indices = store.complete_items(split)
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    rows = []
    for n, index in enumerate(indices, 1):
        item = store.read_item(index)
        for spp in spps or item.total_spps:
            path = out / f"item{index:06d}_spp{spp:04d}.exr"
            row = {"item": index, "spp": spp, "file": path.name}
            if not path.exists():
                buffers = item.buffers(spp)
                t0 = time.perf_counter()
                layers = {"color": denoiser.denoise(buffers)}
                row["seconds"] = round(time.perf_counter() - t0, 4)
                write_exr(str(path), layers, {"item": index, "spp": spp, "half": "denoised"})
            rows.append(row)
        if on_item:
            on_item(n, len(indices))
    summary = out / "denoised.json"
    atomic.write_text(summary, json.dumps({"model": model_path, "store": store_path, "steps": denoiser.steps,
                                           "images": rows}, indent=2))
    return str(summary)
