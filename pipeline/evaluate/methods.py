"""Methods under evaluation.

A method maps full buffers at one total spp (``Item.buffers(spp)``: name -> (H, W, C) float32,
linear HDR) to an (H, W, 3) linear HDR image. A method with ``halves=True`` also needs the item's
two half buffers: ``method_inputs`` then adds them under the keys ``A/<name>`` and ``B/<name>``
(``Item.half`` at spp / 2 each). Methods must not modify the buffers.
"""
from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from pipeline.evaluate import names
from pipeline.nfor import NforParams, nfor
from pipeline.nfor.baselines import gaussian_denoise, nlmeans_denoise
from pipeline.store.item import Item

Buffers = dict[str, np.ndarray]
HALVES = ("A", "B")
#: Std in pixels of the Gaussian baseline.
GAUSSIAN_SIGMA = 1.0


@dataclass(frozen=True)
class Method:
    """``fn(buffers) -> (H, W, 3)``. ``timed=False`` marks a free baseline: it is run once and
    reported at 0 seconds per megapixel. ``halves=True``: ``buffers`` must come from
    ``method_inputs`` (they then hold the half buffers too)."""

    name: str
    fn: Callable[[Buffers], np.ndarray]
    timed: bool = True
    halves: bool = False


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


def _noisy(buffers: Buffers) -> np.ndarray:
    return buffers["color"]


#: The undenoised Monte Carlo estimate.
NOISY = Method(names.NOISY, _noisy, timed=False)
#: Gaussian blur of the colour.
GAUSSIAN = Method(names.GAUSSIAN, lambda b: gaussian_denoise(b["color"], GAUSSIAN_SIGMA))
#: Plain NL-means of the colour (Rousselle distance, 7x7 patches, 19x19 window, k = 0.5).
NLMEANS = Method(names.NLMEANS, lambda b: nlmeans_denoise(b["color"], b["color_var"]))


def nfor_method(params: NforParams | None = None, device: str | None = "cpu", name: str = names.NFOR) -> Method:
    """NFOR from the item's half buffers (a ``halves`` method) on ``device`` (None: CUDA when
    available)."""
    def run(buffers: Buffers) -> np.ndarray:
        return nfor(*split_halves(buffers), params, device).color

    return Method(name, run, halves=True)
