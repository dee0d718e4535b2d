"""Intel Open Image Denoise (``pyoidn``, CPU device) as evaluation methods.

Three qualities (fast, balanced, high) times three input sets:

- ``color``: the noisy colour alone;
- ``aux``: colour with the noisy albedo and normal buffers (OIDN's default: it expects noisy
  auxiliaries and denoises them implicitly);
- ``clean``: albedo and normal first denoised by their own OIDN filters (same quality), then
  passed with ``cleanAux`` set, OIDN's recommended path for noisy auxiliaries.

The colour is HDR (``hdr=True``). Inputs are passed as they are (non-finite values included): how
OIDN copes with them is what the stability suite measures. One device per thread count and one
filter per (inputs, quality) are created per process and re-bound and committed on every call,
as ``pyoidn.denoise`` does; calls are serialised by a lock.
"""
from __future__ import annotations

import threading
from functools import partial

import numpy as np
import pyoidn

from pipeline.core.threads import cpu_threads
from pipeline.evaluate.names import OIDN_INPUTS as AUX_MODES
from pipeline.evaluate.names import OIDN_QUALITIES as QUALITIES
from pipeline.score.method import Buffers, Method

DEVICE = "cpu"

_QUALITY_CODES = {"fast": pyoidn.OIDN_QUALITY_FAST, "balanced": pyoidn.OIDN_QUALITY_BALANCED,
                  "high": pyoidn.OIDN_QUALITY_HIGH}
_LOCK = threading.Lock()
_DEVICES: dict[int, pyoidn.Device] = {}
_FILTERS: dict[tuple[int, str, str], pyoidn.Filter] = {}


def _rgb(img: np.ndarray) -> np.ndarray:
    return np.ascontiguousarray(img, dtype=np.float32)


def _device(threads: int) -> pyoidn.Device:
    """The CPU device of ``threads`` threads (0: ``cpu_threads()``), not pinned to cores: pinned
    threads cannot leave a core that another process holds."""
    if threads not in _DEVICES:
        dev = pyoidn.Device(pyoidn.OIDN_DEVICE_TYPE_CPU)
        dev.set_int("numThreads", threads or cpu_threads())
        dev.set_bool("setAffinity", False)
        dev.commit()
        _raise_on_error(dev, "device creation")
        _DEVICES[threads] = dev
    return _DEVICES[threads]


def _raise_on_error(dev: pyoidn.Device, what: str) -> None:
    err = dev.get_error()
    if err is not None:
        raise RuntimeError(f"OIDN {what} failed: {err}")


def run_filter(images: dict[str, np.ndarray], quality: str, threads: int = 0, **flags: bool) -> np.ndarray:
    """OIDN's RT filter on ``images`` (slot 'color' | 'albedo' | 'normal' -> (H, W, 3) float32;
    albedo or normal alone prefilters that buffer) with bool ``flags`` ('hdr', 'cleanAux'), on
    a CPU device with ``threads`` worker threads (0: ``pipeline.core.threads.cpu_threads()``).
    Returns a new (H, W, 3)."""
    images = {slot: _rgb(img) for slot, img in images.items()}
    out = np.empty_like(next(iter(images.values())))
    with _LOCK:
        dev = _device(threads)
        key = (threads, "+".join(sorted(images)), quality)
        flt = _FILTERS.get(key)
        if flt is None:
            flt = _FILTERS[key] = pyoidn.Filter(dev, pyoidn.OIDN_FILTER_TYPE_RT)
        for slot, img in images.items():
            flt.set_image(slot, img, pyoidn.OIDN_FORMAT_FLOAT3)
        flt.set_image(pyoidn.OIDN_IMAGE_OUTPUT, out, pyoidn.OIDN_FORMAT_FLOAT3)
        for name, value in flags.items():
            flt.set_bool(name, value)
        flt.set_quality(_QUALITY_CODES[quality])
        flt.commit()
        flt.execute()
        _raise_on_error(dev, f"filter on {key[1]}")
    return out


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
