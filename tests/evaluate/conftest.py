"""Synthetic held-out items for evaluation tests."""
from __future__ import annotations

import numpy as np
import pytest

from pipeline.store.item import FEATURE_CHANNELS, Item


def synthetic_item(index: int, scene: str, ladder: list[int], size: int = 24, seed: int = 0) -> Item:
    """A validation item whose colour halves are the reference plus noise of std 1/sqrt(spp)."""
    rng = np.random.default_rng(seed + index)
    yy, xx = np.mgrid[0:size, 0:size] / size
    reference = np.stack([xx, yy, 0.5 * (xx + yy)], axis=-1).astype(np.float32) * 1.5
    halves = {}
    for half in ("A", "B"):
        bufs = {}
        for feature, c in FEATURE_CHANNELS.items():
            base = reference[..., :c] if feature == "color" else rng.random((size, size, c))
            noise = np.stack([rng.normal(0, 1 / np.sqrt(s), (size, size, c)) for s in ladder])
            bufs[feature] = (base + noise).astype(np.float32)
            bufs[feature + "_var"] = np.stack([np.full((size, size, c), 1 / s) for s in ladder]).astype(np.float32)
        halves[half] = bufs
    return Item(index, ladder, halves, reference, {"split": "validation", "scene": scene})


@pytest.fixture
def items() -> list[Item]:
    return [synthetic_item(0, "box", [1, 2, 4]), synthetic_item(1, "box", [1, 2, 4]), synthetic_item(2, "spheres", [1, 2, 4])]
