"""What is scored: a ``Method``, a denoiser under a name, and the inputs it receives.

A method maps full buffers at one total spp (``Item.buffers(spp)``: name -> (H, W, C) float32,
linear HDR) to an (H, W, 3) linear HDR image. A method with ``halves=True`` also needs the item's
two half buffers: ``method_inputs`` then adds them under the keys ``A/<name>`` and ``B/<name>``
(``Item.half`` at spp / 2 each). Methods must not modify the buffers. Any callable denoiser
(a trained network's ``Denoiser.denoise``, a filter) becomes one with ``Method(name, fn)``.
"""
from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from pipeline.store.item import Item

Buffers = dict[str, np.ndarray]
HALVES = ("A", "B")


@dataclass(frozen=True)
class KernelSplit:
    """A kernel predictor on one input, (H, W, 3) linear: its ``output`` K*x and its kernels
    applied to the reference, ``filtered_reference`` K*y."""

    output: np.ndarray
    filtered_reference: np.ndarray


#: ``split(buffers, reference)``: the ``KernelSplit`` of a kernel predictor, or None where it has none.
Split = Callable[[Buffers, np.ndarray], KernelSplit | None]


@dataclass(frozen=True)
class Method:
    """``fn(buffers) -> (H, W, 3)``. ``timed=False`` marks a free baseline: it is run once and
    reported at 0 seconds per megapixel. ``halves=True``: ``buffers`` must come from
    ``method_inputs`` (they then hold the half buffers too). ``split``: the bias/variance split of
    a kernel predictor. ``device``: where it runs, in words."""

    name: str
    fn: Callable[[Buffers], np.ndarray]
    timed: bool = True
    halves: bool = False
    split: Split | None = None
    device: str = "cpu"


def method_inputs(method: Method, item: Item, spp: int) -> Buffers:
    """What ``method`` receives for ``item`` at total ``spp``: ``item.buffers(spp)``, plus, for a
    method with ``halves``, every buffer of half h in 'A', 'B' at spp / 2 as ``h/<name>``."""
    buffers = item.buffers(spp)
    if method.halves:
        for h in HALVES:
            buffers.update({f"{h}/{k}": v for k, v in item.half(h, spp // 2).items()})
    return buffers


def split_halves(buffers: Buffers) -> tuple[Buffers, Buffers]:
    """The half buffers (A, B) that ``method_inputs`` added to ``buffers``."""
    out = tuple({k[2:]: v for k, v in buffers.items() if k.startswith(h + "/")} for h in HALVES)
    if not out[0] or not out[1]:
        raise ValueError("this method needs the half buffers: pass method_inputs(method, item, spp), "
                         "not Item.buffers(spp)")
    return out


def finite(img: np.ndarray) -> np.ndarray:
    """``img`` with NaN and +-inf replaced by 0 (a copy only where needed)."""
    img = np.asarray(img)
    return img if np.isfinite(img).all() else np.nan_to_num(img, nan=0.0, posinf=0.0, neginf=0.0)


def scene_of(item: Item) -> str:
    """``item.attrs['scene']``, 'unknown' if absent."""
    return str(item.attrs.get("scene", "unknown"))
