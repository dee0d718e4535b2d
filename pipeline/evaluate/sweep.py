"""The model-size sweep: one model per grid point, trained on the same patches (by the caller:
``pipeline.train.train`` per ``sweep_configs`` entry), scored per scene on validation items (what
the selection rule sees) and on test items (reported only)."""
from __future__ import annotations

from pipeline.score.aggregate import means
from pipeline.score.loop import score
from pipeline.score.method import Method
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


def scene_relmse(method: Method, items: list[Item], trim: float) -> dict[str, float]:
    """Scene -> mean relMSE of ``method`` over the scene's items and total spps, plus
    ``ALL_SCENES`` over every item when there are two or more scenes."""
    return means(score([method], items, metrics=("relmse",), trim=trim), "relmse", lambda r: r.scene, ALL_SCENES)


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
        method = Method(name, denoiser.denoise)
        tested = scene_relmse(method, test, trim)
        for scene, err in scene_relmse(method, validation, trim).items():
            rows.append(ModelSelectionRow(scene=scene, model=name, blocks=denoiser.cfg.blocks,
                                          channels=denoiser.cfg.channels, kernel_size=denoiser.cfg.kernel_size,
                                          params=cost.params, flops_per_mpx=cost.flops_per_mpx, val_relmse=err,
                                          test_relmse=tested.get(scene)))
    return rows
