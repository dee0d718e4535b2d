"""OIDN's RT filter through ``pyoidn`` (CPU device), with its stock weights or user weights.

User weights are a TZA blob handed to the filter by OIDN's C call
``oidnSetSharedFilterData(filter, "weights", ptr, byteSize)`` (``libOpenImageDenoise``; pyoidn
does not wrap it, so it is called through ctypes on pyoidn's filter handle). OIDN reads the blob
at commit and execute, so the bytes stay referenced by the cached filter for as long as it lives.
The blob replaces whatever network the filter's inputs and quality would pick, and OIDN keeps its
own input and output processing (``pipeline.oidn.transfer``), so a blob runs at OIDN's speed.

One device per thread count and up to ``MAX_FILTERS`` filters (per inputs, quality, flags and
weights) are kept per process; calls are serialised by a lock.
"""
from __future__ import annotations

import ctypes
import threading
from collections import OrderedDict
from functools import cache
from pathlib import Path

import numpy as np
import pyoidn

from pipeline.core.threads import cpu_threads

QUALITIES = {"fast": pyoidn.OIDN_QUALITY_FAST, "balanced": pyoidn.OIDN_QUALITY_BALANCED,
             "high": pyoidn.OIDN_QUALITY_HIGH}
MAX_FILTERS = 16
_LOCK = threading.Lock()
_DEVICES: dict[int, pyoidn.Device] = {}
#: key -> (filter, the weights blob it holds or None)
_FILTERS: OrderedDict[tuple, tuple[pyoidn.Filter, bytes | None]] = OrderedDict()


def library_dir() -> Path:
    """The folder of the OIDN shared libraries that ``pyoidn`` loads (its ``oidn/lib``)."""
    return Path(pyoidn.__file__).resolve().parent / "oidn" / "lib"


@cache
def _capi() -> ctypes.CDLL:
    lib = ctypes.CDLL(str(library_dir() / "libOpenImageDenoise.so.2"))
    lib.oidnSetSharedFilterData.argtypes = [ctypes.c_void_p, ctypes.c_char_p, ctypes.c_void_p, ctypes.c_size_t]
    lib.oidnSetSharedFilterData.restype = None
    return lib


def _handle(flt: pyoidn.Filter) -> int:
    return int(pyoidn.capi.oidn_ffi.cast("uintptr_t", flt._filter))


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


def _filter(key: tuple, threads: int, weights: bytes | None) -> pyoidn.Filter:
    """The cached filter of ``key``, created (with ``weights`` set on it) when missing."""
    if key in _FILTERS:
        _FILTERS.move_to_end(key)
        return _FILTERS[key][0]
    flt = pyoidn.Filter(_device(threads), pyoidn.OIDN_FILTER_TYPE_RT)
    if weights is not None:
        _capi().oidnSetSharedFilterData(_handle(flt), b"weights", weights, len(weights))
    _FILTERS[key] = (flt, weights)
    while len(_FILTERS) > MAX_FILTERS:
        _FILTERS.popitem(last=False)[1][0].release()
    return flt


def run_filter(images: dict[str, np.ndarray], quality: str = "high", threads: int = 0,
               weights: bytes | None = None, **flags: bool) -> np.ndarray:
    """OIDN's RT filter on ``images`` (slot 'color' | 'albedo' | 'normal' -> (H, W, 3) float32;
    albedo or normal alone prefilters that buffer) with bool ``flags`` ('hdr', 'cleanAux') at
    ``quality`` ('fast', 'balanced', 'high'), on a CPU device of ``threads`` worker threads (0:
    ``pipeline.core.threads.cpu_threads()``); ``weights``: a TZA blob run instead of OIDN's own
    network. Returns a new (H, W, 3) float32."""
    if quality not in QUALITIES:
        raise ValueError(f"quality must be one of {sorted(QUALITIES)}, got {quality!r}")
    images = {slot: np.ascontiguousarray(img, dtype=np.float32) for slot, img in images.items()}
    out = np.empty_like(next(iter(images.values())))
    slots = "+".join(sorted(images))
    key = (threads, slots, quality, tuple(sorted(flags.items())), None if weights is None else id(weights))
    with _LOCK:
        flt = _filter(key, threads, weights)
        for slot, img in images.items():
            flt.set_image(slot, img, pyoidn.OIDN_FORMAT_FLOAT3)
        flt.set_image(pyoidn.OIDN_IMAGE_OUTPUT, out, pyoidn.OIDN_FORMAT_FLOAT3)
        for name, value in flags.items():
            flt.set_bool(name, value)
        flt.set_quality(QUALITIES[quality])
        flt.commit()
        flt.execute()
        _raise_on_error(_device(threads), f"filter on {slots}" + (" with user weights" if weights else ""))
    return out
