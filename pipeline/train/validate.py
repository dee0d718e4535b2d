"""Validation on held-out items during training: whole images at every total spp, scored by
``pipeline.score`` as the evaluation scores (untrimmed): relMSE and MAPE on linear values, SSIM
on tone-mapped values; means over items x total spp.
"""
from __future__ import annotations

import os
from collections.abc import Sequence

import numpy as np

from pipeline.dataset.sound import sound_items
from pipeline.score.aggregate import mean, means
from pipeline.score.loop import score
from pipeline.score.method import Method
from pipeline.store import DatasetStore, Item
from pipeline.train.checkpoint import Denoiser

Validation = Sequence[Item] | str | os.PathLike | None
METRICS = ("relmse", "mape", "ssim")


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


def validate(denoiser: Denoiser, items: Sequence[Item]) -> dict:
    """{'relmse', 'mape', 'ssim'}: means over every item and total spp; with items of two or
    more scenes also 'by_scene': scene -> relMSE mean over its items and total spp (a model that
    gains on some scenes and loses on others shows it)."""
    rows = score([Method("model", denoiser.denoise)], items, metrics=METRICS)
    out: dict = {name: mean(rows, name) for name in METRICS}
    scenes = means(rows, "relmse", lambda r: r.scene)
    if len(scenes) > 1:
        out["by_scene"] = dict(sorted(scenes.items()))
    return out


def selection_score(entry: dict) -> float:
    """What checkpoints are ranked by (lower is better): the geometric mean over scenes of each
    scene's validation relMSE, so every scene counts alike (the pooled mean is the noisiest
    scene's: on the library, a fine-tune 0.95x stock pooled was worse in four scenes of five);
    the relMSE itself with one scene."""
    scenes = entry.get("by_scene")
    return float(np.exp(np.mean(np.log(np.maximum(list(scenes.values()), 1e-30))))) if scenes else entry["relmse"]


def losses_to_start(validations: Sequence[dict], kept: dict) -> list[str]:
    """Where the ``kept`` validation entry is worse than the first of ``validations`` (a
    fine-tune's step 0: the model it started from), one line per scene (or for the pooled relMSE
    with one scene), with the ratio; a kept entry that is the first itself is one line too."""
    first = validations[0]
    if kept["step"] == first["step"]:
        return [f"no checkpoint scored better than step {first['step']} (the start) on validation"]
    pairs = ([(f"scene {sc}", kept["by_scene"].get(sc, np.inf), err) for sc, err in first["by_scene"].items()]
             if "by_scene" in first else [("validation", kept["relmse"], first["relmse"])])
    return [f"{what}: relMSE {now:.3g} is {now / before:.3f}x the start's {before:.3g} (step {kept['step']})"
            for what, now, before in pairs if now > before]
