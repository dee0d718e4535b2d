"""Intel Open Image Denoise (``pyoidn``, CPU device) as evaluation methods.

Three qualities (fast, balanced, high) times three input sets:

- ``color``: the noisy colour alone;
- ``aux``: colour with the noisy albedo and normal buffers (OIDN's default: it expects noisy
  auxiliaries and denoises them implicitly);
- ``clean``: albedo and normal first denoised by their own OIDN filters (same quality), then
  passed with ``cleanAux`` set, OIDN's recommended path for noisy auxiliaries.

The colour is HDR (``hdr=True``). Inputs are passed as they are (non-finite values included): how
OIDN copes with them is what the stability suite measures. The filter runs through
``pipeline.oidn.runtime.run_filter`` (cached devices and filters, calls serialised).
"""
from __future__ import annotations

from functools import partial

import numpy as np

from pipeline.evaluate.names import OIDN_INPUTS as AUX_MODES
from pipeline.evaluate.names import OIDN_QUALITIES as QUALITIES
from pipeline.oidn.runtime import run_filter
from pipeline.score.method import Buffers, Method

DEVICE = "cpu"


def oidn_denoise(buffers: Buffers, quality: str, aux: str, threads: int = 0) -> np.ndarray:
    """(H, W, 3) float32 linear HDR output of OIDN on ``buffers`` (``Item.buffers``)."""
    if quality not in QUALITIES or aux not in AUX_MODES:
        raise ValueError(f"quality must be one of {QUALITIES} and aux one of {AUX_MODES}, got {quality!r}, {aux!r}")
    if aux == "color":
        return run_filter({"color": buffers["color"]}, quality, threads, hdr=True)
    albedo, normal = buffers["albedo"], buffers["normal"]
    if aux == "clean":
        albedo = run_filter({"albedo": albedo}, quality, threads)
        normal = run_filter({"normal": normal}, quality, threads)
    return run_filter({"color": buffers["color"], "albedo": albedo, "normal": normal}, quality, threads,
                      hdr=True, cleanAux=aux == "clean")


def oidn_method(name: str, device: str = "cpu", threads: int = 0, quality: str = "high", aux: str = "clean"
                ) -> Method:
    """OIDN of ``quality`` on input set ``aux`` as method ``name``, on ``threads`` CPU threads
    (0: OIDN's choice; OIDN runs on the CPU whatever ``device`` says)."""
    label = DEVICE + (f", {threads} threads" if threads else "")
    return Method(name, partial(oidn_denoise, quality=quality, aux=aux, threads=threads), device=label)
