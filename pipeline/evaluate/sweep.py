"""The model-size sweep: one model per grid point, trained on the same patches, scored per scene."""
from __future__ import annotations

import os
from collections import defaultdict

import numpy as np

from pipeline.evaluate.metrics import relmse
from pipeline.evaluate.run import scene_of
from pipeline.store.item import Item
from pipeline.train.checkpoint import load_denoiser
from pipeline.train.cost import model_cost
from pipeline.train.loop import train
from schemas.report import ModelSelectionRow
from schemas.run import ModelSweepConfig, TrainingConfig


def sweep_configs(base: TrainingConfig, grid: ModelSweepConfig) -> dict[str, TrainingConfig]:
    """Name ``b{blocks}-c{channels}-k{kernel}`` -> ``base`` with that grid point and the sweep's
    steps (no time budget, so every model gets the same training)."""
    out = {}
    for blocks in grid.blocks:
        for channels in grid.channels:
            for k in grid.kernel_sizes:
                doc = {**base.model_dump(), "blocks": blocks, "channels": channels, "kernel_size": k,
                       "steps": grid.steps, "time_budget_s": None}
                out[f"b{blocks}-c{channels}-k{k}"] = TrainingConfig.model_validate(doc)
    return out


def validation_relmse(path: str, items: list[Item], trim: float) -> dict[str, float]:
    """Scene -> mean relMSE of the checkpoint at ``path`` over the scene's items and total spps."""
    denoiser = load_denoiser(path)
    errors: dict[str, list[float]] = defaultdict(list)
    for item in items:
        for spp in item.total_spps:
            errors[scene_of(item)].append(relmse(denoiser.denoise(item.buffers(spp)), item.reference, trim))
    return {scene: float(np.mean(v)) for scene, v in errors.items()}


def sweep_models(patch_store: str, base: TrainingConfig, grid: ModelSweepConfig, items: list[Item],
                 out_dir: str, trim: float = 0.0) -> list[ModelSelectionRow]:
    """Train every grid point on ``patch_store`` into ``out_dir/NAME/`` and score it on the
    validation ``items``: one unselected row per (scene, model)."""
    rows = []
    for name, cfg in sweep_configs(base, grid).items():
        path = train(patch_store, cfg, os.path.join(out_dir, name))
        cost = model_cost(cfg)
        for scene, err in validation_relmse(path, items, trim).items():
            rows.append(ModelSelectionRow(scene=scene, model=name, blocks=cfg.blocks, channels=cfg.channels,
                                          kernel_size=cfg.kernel_size, params=cost.params,
                                          flops_per_mpx=cost.flops_per_mpx, val_relmse=err))
    return rows
