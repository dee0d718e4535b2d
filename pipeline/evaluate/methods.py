"""The noisy input and the classical baselines as evaluation methods (``pipeline.score.method``),
each built by name from the registry (``pipeline.evaluate.names.BUILTINS``)."""
from __future__ import annotations

import numpy as np

from pipeline.evaluate.models import device_name
from pipeline.nfor import NforParams, nfor
from pipeline.nfor.baselines import gaussian_denoise, nlmeans_denoise
from pipeline.score.method import Buffers, Method, split_halves
from pipeline.train.device import resolve_device

#: Std in pixels of the Gaussian baseline.
GAUSSIAN_SIGMA = 1.0


def _noisy(buffers: Buffers) -> np.ndarray:
    return buffers["color"]


def noisy(name: str, device: str = "cpu", threads: int = 0) -> Method:
    """The undenoised Monte Carlo estimate (free: not timed)."""
    return Method(name, _noisy, timed=False)


def gaussian(name: str, device: str = "cpu", threads: int = 0) -> Method:
    """Gaussian blur of the colour, std ``GAUSSIAN_SIGMA`` pixels."""
    return Method(name, lambda b: gaussian_denoise(b["color"], GAUSSIAN_SIGMA))


def nlmeans(name: str, device: str = "cpu", threads: int = 0) -> Method:
    """Plain NL-means of the colour (Rousselle distance, 7x7 patches, 19x19 window, k = 0.5)."""
    return Method(name, lambda b: nlmeans_denoise(b["color"], b["color_var"]))


def nfor_method(name: str = "nfor", device: str = "cpu", threads: int = 0, params: NforParams | None = None
                ) -> Method:
    """NFOR from the item's half buffers (a ``halves`` method) on ``device`` ('auto': CUDA when
    available)."""
    where = None if device == "auto" else device

    def run(buffers: Buffers) -> np.ndarray:
        return nfor(*split_halves(buffers), params, where).color

    return Method(name, run, halves=True, device=device_name(resolve_device(device)))
