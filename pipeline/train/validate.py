"""Validation on held-out items during training: whole images at every total spp.

Scores are means over items x total spp, in float64: relMSE and MAPE on linear values (``loss``)
and SSIM on tone-mapped values (``ssim.ssim``: the evaluation's SSIM, but for the tone map's
floor of 1e-4 in near-black pixels).
"""
from __future__ import annotations

import os
from collections.abc import Sequence

import numpy as np
import torch

from pipeline.dataset.sound import sound_items
from pipeline.store import DatasetStore, Item
from pipeline.train.checkpoint import Denoiser
from pipeline.train.loss import mape, relmse
from pipeline.train.ssim import ssim

Validation = Sequence[Item] | str | os.PathLike | None
METRICS = {"relmse": relmse, "mape": mape, "ssim": ssim}


def validation_items(source: Validation) -> list[Item]:
    """Items as given, or the 'validation' items of the dataset store at that path, each
    verified (``sound_items``: a damaged or missing one is a StoreError naming it)."""
    if source is None:
        return []
    if isinstance(source, (str, os.PathLike)):
        store = DatasetStore(str(source))
        indices = sound_items(store, "validation")
        if not indices:
            raise ValueError(f"dataset store {source} has no complete validation items")
        source = [store.read_item(i) for i in indices]
    missing = [it.index for it in source if it.reference is None]
    if missing:
        raise ValueError(f"validation items {missing} have no reference")
    return list(source)


def _image(img: np.ndarray) -> torch.Tensor:
    return torch.from_numpy(np.asarray(img, dtype=np.float64)).permute(2, 0, 1)[None]


def validate(denoiser: Denoiser, items: Sequence[Item]) -> dict[str, float]:
    """{'relmse', 'mape', 'ssim'}: means over every item and total spp."""
    scores: dict[str, list[float]] = {name: [] for name in METRICS}
    for item in items:
        reference = _image(item.reference)
        for spp in item.total_spps:
            out = _image(denoiser.denoise(item.buffers(spp)))
            for name, metric in METRICS.items():
                scores[name].append(float(metric(out, reference)))
    return {k: float(np.mean(v)) for k, v in scores.items()}
