"""The model-size sweep: one model per grid point, trained on the same patches (by the caller:
``pipeline.train.train`` per ``sweep_configs`` entry), scored per scene on validation items (what
the selection rule sees) and on test items (reported only)."""
from __future__ import annotations

from collections import defaultdict

import numpy as np

from pipeline.evaluate.metrics import relmse
from pipeline.evaluate.run import scene_of
from pipeline.store.item import Item
from pipeline.train.checkpoint import load_denoiser
from pipeline.train.cost import model_cost
from schemas.report import ALL_SCENES, ModelSelectionRow
from schemas.run import ModelSweepConfig, TrainingConfig


def sweep_configs(base: TrainingConfig, grid: ModelSweepConfig) -> dict[str, TrainingConfig]:
    """Name ``b{blocks}-c{channels}-k{kernel}`` -> ``base`` with that grid point and the sweep's
    steps, trained from scratch (no ``init_from``; no time budget, so every model gets the same
    training)."""
    out = {}
    for blocks in grid.blocks:
        for channels in grid.channels:
            for k in grid.kernel_sizes:
                doc = {**base.model_dump(), "blocks": blocks, "channels": channels, "kernel_size": k,
                       "steps": grid.steps, "time_budget_s": None, "init_from": None}
                out[f"b{blocks}-c{channels}-k{k}"] = TrainingConfig.model_validate(doc)
    return out


def scene_relmse(denoise, items: list[Item], trim: float) -> dict[str, float]:
    """Scene -> mean relMSE of ``denoise`` over the scene's items and total spps, plus
    ``ALL_SCENES`` over every item when there are two or more scenes."""
    errors: dict[str, list[float]] = defaultdict(list)
    for item in items:
        for spp in item.total_spps:
            errors[scene_of(item)].append(relmse(denoise(item.buffers(spp)), item.reference, trim))
    if len(errors) > 1:
        errors[ALL_SCENES] = [e for v in list(errors.values()) for e in v]
    return {scene: float(np.mean(v)) for scene, v in errors.items()}


def score_sweep(checkpoints: dict[str, str], validation: list[Item], test: list[Item], trim: float = 0.0
                ) -> list[ModelSelectionRow]:
    """One unselected row per (scene, model) of the trained ``checkpoints`` (name -> path): its
    validation relMSE and, where the scene has test items, its test relMSE."""
    if not validation:
        raise ValueError("the model-size sweep selects on validation items and the store has none; set the "
                         "dataset's validation_count >= 1 or disable evaluation.model_sweep")
    rows = []
    for name, path in checkpoints.items():
        denoiser = load_denoiser(path)
        cost = model_cost(denoiser.cfg)
        tested = scene_relmse(denoiser.denoise, test, trim)
        for scene, err in scene_relmse(denoiser.denoise, validation, trim).items():
            rows.append(ModelSelectionRow(scene=scene, model=name, blocks=denoiser.cfg.blocks,
                                          channels=denoiser.cfg.channels, kernel_size=denoiser.cfg.kernel_size,
                                          params=cost.params, flops_per_mpx=cost.flops_per_mpx, val_relmse=err,
                                          test_relmse=tested.get(scene)))
    return rows
