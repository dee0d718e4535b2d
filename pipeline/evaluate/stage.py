"""The evaluation stage: the store's held-out items, every selected method (noisy input, baselines,
OIDN, trained models) at every total spp, the stability suite and the model-size sweep, written
as an HTML + JSON report."""
from __future__ import annotations

import os

from pipeline.core import progress
from pipeline.evaluate.catalog import Entry, available, select
from pipeline.evaluate.heldout import held_out_space, render_held_out
from pipeline.evaluate.host import host_description, torch_threads
from pipeline.evaluate.report import write_report
from pipeline.evaluate.run import evaluate
from pipeline.evaluate.selection import select_smallest
from pipeline.evaluate.stability import stability_matrix
from pipeline.evaluate.stress import StressCase, item_case, nearest_spp, stress_cases
from pipeline.evaluate.sweep import sweep_models
from pipeline.store import DatasetStore, StoreError
from pipeline.store.item import Item
from schemas.report import EvaluationReport, MetricSettings, ModelSelectionRow, StabilityRow, StressCaseInfo
from schemas.run import DatasetConfig, EvaluationConfig, ModelSpec, TrainingConfig

#: Default method name of the run's own model.
RUN_MODEL_NAME = "kpcn"
CACHE_DIR = "cache"
SWEEP_DIR = "sweep"


def _stability(store: DatasetStore, item: Item, entries: list[Entry], cfg: EvaluationConfig,
               cache_dir: str) -> tuple[list[StressCaseInfo], list[StabilityRow]]:
    s = cfg.stability
    cases: list[StressCase] = stress_cases(item, s.spp, s.seed)
    space, description = held_out_space(DatasetConfig.model_validate(store.attrs["dataset"]).space, s.held_out_space)
    held = render_held_out(store, space, s.held_out_reference_spp, cache_dir)
    spp = nearest_spp(held, s.spp)
    cases.append(item_case("held_out_scene", f"{description}; {spp} spp, reference {s.held_out_reference_spp} spp",
                           held, spp))
    infos = [StressCaseInfo(name=c.name, description=c.description, spp=c.spp) for c in cases]
    return infos, stability_matrix([e.method for e in entries], cases, repeats=1, trim=cfg.trim)


def _sweep(patch_store: str | None, training: TrainingConfig | None, items: list[Item], cfg: EvaluationConfig,
           out_dir: str) -> list[ModelSelectionRow]:
    if patch_store is None or training is None:
        raise ValueError("evaluation.model_sweep is enabled: pass patch_store and training to evaluate_store")
    rows = sweep_models(patch_store, training, cfg.model_sweep, items, os.path.join(out_dir, SWEEP_DIR), cfg.trim)
    return select_smallest(rows, cfg.model_sweep.tolerance)


def evaluate_store(store_path: str, model_path: str | None, cfg: EvaluationConfig, out_dir: str, *,
                   patch_store: str | None = None, training: TrainingConfig | None = None) -> tuple[str, str]:
    """Evaluate the selected methods (``cfg.methods``; models: ``cfg.models``, default
    ``model_path`` as 'kpcn') on the store's validation items, run the stability suite and, when
    enabled, the model-size sweep (trained on ``patch_store`` with ``training``'s settings), all
    with ``cfg.threads`` torch threads; returns the (html, json) report paths."""
    with torch_threads(cfg.threads):
        return _evaluate_store(store_path, model_path, cfg, out_dir, patch_store, training)


def _evaluate_store(store_path: str, model_path: str | None, cfg: EvaluationConfig, out_dir: str,
                    patch_store: str | None, training: TrainingConfig | None) -> tuple[str, str]:
    store = DatasetStore(store_path)
    indices = store.complete_items("validation")
    if not indices:
        raise StoreError(f"{store_path!r} has no complete validation items to evaluate on")
    items = [store.read_item(i) for i in indices]
    specs = cfg.models or ([ModelSpec(name=RUN_MODEL_NAME, path=model_path)] if model_path else [])
    entries = select(available(specs, cfg.device, cfg.threads or 0), cfg.methods)
    phases = 1 + cfg.stability.enabled + cfg.model_sweep.enabled
    progress.emit("evaluate", 0, phases)
    rows, strips = evaluate(items, [e.method for e in entries], repeats=cfg.timing_repeats, flip=cfg.flip,
                            timing_budget_s=cfg.timing_budget_s, trim=cfg.trim,
                            splits={e.method.name: e.split for e in entries if e.split is not None})
    if cfg.strip_spp is not None:
        strips = [s for s in strips if s.spp == cfg.strip_spp] or strips
    done = 1
    progress.emit("evaluate", done, phases)
    cases, stability = [], []
    if cfg.stability.enabled:
        cases, stability = _stability(store, items[0], entries, cfg, os.path.join(out_dir, CACHE_DIR))
        done += 1
        progress.emit("evaluate", done, phases)
    selection = _sweep(patch_store, training, items, cfg, out_dir) if cfg.model_sweep.enabled else []
    report = EvaluationReport(
        store=store_path, model=specs[0].path if specs else None, models={s.name: s.path for s in specs},
        variant=str(store.attrs.get("variant")), items=indices, host=host_description(),
        metrics=MetricSettings(trim=cfg.trim, flip_exposures=(cfg.flip.start_exposure, cfg.flip.stop_exposure,
                                                              cfg.flip.exposures), flip_ppd=cfg.flip.ppd),
        methods=[e.info for e in entries], results=rows, stress_cases=cases, stability=stability,
        selection_tolerance=cfg.model_sweep.tolerance if selection else None, model_selection=selection,
    )
    paths = write_report(report, strips, out_dir, cfg.crop_size)
    progress.emit("evaluate", phases, phases)
    return paths
