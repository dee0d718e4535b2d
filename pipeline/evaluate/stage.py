"""The evaluation stage. ``evaluate_store`` only scores: every selected method (noisy input,
baselines, OIDN, trained models) on the store's test items and the held-out items at every total
spp, the stability suite, timing at a stated size, the choice among the trained models per scene
(validation items select, test items are reported) and the learning-speed study's from-scratch
checkpoints (the same); written as an HTML + JSON report. The
held-out items and the sweep's checkpoints are made beforehand (``pipeline.flows.compose.evaluate_run``:
by their own tasks in the evaluate-model flow, or one after another in this process)."""
from __future__ import annotations

import numpy as np

from pipeline.core import progress
from pipeline.evaluate.catalog import Entry, available, select
from pipeline.evaluate.choice import score_models
from pipeline.evaluate.heldout import store_dataset
from pipeline.evaluate.heldout_spaces import seen_scenes
from pipeline.evaluate.host import host_description, torch_threads
from pipeline.evaluate.identical import IdenticalOutputs
from pipeline.evaluate.models import run_model_name
from pipeline.evaluate.run import evaluate
from pipeline.evaluate.selection import CHOICE_TOLERANCE, select_fastest, select_smallest
from pipeline.evaluate.stability import stability_matrix
from pipeline.evaluate.stress import StressCase, item_case, nearest_spp, stress_cases
from pipeline.evaluate.sweep import score_sweep
from pipeline.evaluate.timing import WARMUP, tiled_item, time_method
from pipeline.report.page import write_report
from pipeline.report.summary import failure_lines
from pipeline.score.aggregate import aggregate
from pipeline.score.floor import noise_floor
from pipeline.score.method import method_inputs, scene_of
from pipeline.store import DatasetStore, StoreError
from pipeline.store.item import Item
from schemas.report import (
    EvaluationReport,
    ItemInfo,
    ItemResultRow,
    MethodTiming,
    MetricSettings,
    StressCaseInfo,
    TimingSettings,
)
from schemas.run import EvaluationConfig, ModelSpec

SWEEP_DIR = "sweep"
#: Phases of the ``evaluate`` progress events.
PHASES = ("main evaluation", "stability suite", "timing", "model-size sweep", "report")


def _items(store: DatasetStore, split: str) -> list[Item]:
    return [store.read_item(i) for i in store.complete_items(split)]


def _cases(test: Item, held_out: list[Item], cfg: EvaluationConfig) -> list[StressCase]:
    s = cfg.stability
    cases = stress_cases(test, s.spp, s.seed)
    if s.held_out and held_out:
        item = held_out[0]
        spp = nearest_spp(item, s.spp)
        cases.append(item_case("held_out_scene", f"item {item.index} of the held-out scene {scene_of(item)}, "
                                                 f"{spp} spp", item, spp, held_out=True))
    return cases


def _item_info(item: Item, held_out: bool, store: str) -> ItemInfo:
    floor = noise_floor(item)
    return ItemInfo(index=item.index, scene=scene_of(item), split=item.split, held_out=held_out, store=store,
                    reference_spp=floor.reference_spp, noise_floor=floor.value, floor_source=floor.source)


def _timing(entries: list[Entry], item: Item, cfg: EvaluationConfig) -> tuple[dict[str, MethodTiming], TimingSettings]:
    size = cfg.timing_size
    big = tiled_item(item, size) if size is not None else item
    spp = item.total_spps[-1]
    h, w = big.reference.shape[:2]
    source = f"test item {item.index}" + (f" tiled to {size} x {size}" if size is not None else ", own size")
    timings = {e.method.name: time_method(e.method, method_inputs(e.method, big, spp), cfg.timing_repeats)
               for e in entries}
    return timings, TimingSettings(width=w, height=h, spp=spp, source=source, repeats=cfg.timing_repeats,
                                   warmup=WARMUP, threads=cfg.threads, host=host_description())


def _normal_errors(per_item: list[ItemResultRow], inputs: set[str]) -> dict[tuple[str, bool, int], float]:
    """(method, held out, spp) -> mean relMSE over those items, for every method but ``inputs``."""
    groups: dict[tuple[str, bool, int], list[float]] = {}
    for r in per_item:
        if r.method not in inputs:
            groups.setdefault((r.method, r.held_out, r.spp), []).append(r.relmse)
    return {k: float(np.mean(v)) for k, v in groups.items()}


def evaluate_store(store_path: str, model_path: str | None, cfg: EvaluationConfig, out_dir: str, *,
                   held_out_store: str | None = None, sweep: dict[str, str] | None = None) -> tuple[str, str]:
    """Score the selected methods (``cfg.methods``; models: ``cfg.models``, default ``model_path``
    as 'kpcn') on the store's test items and the test items of ``held_out_store``, run the
    stability suite and score the sweep's checkpoints (``sweep``: name -> path), all with
    ``cfg.threads`` torch threads; returns the (html, json) report paths."""
    with torch_threads(cfg.threads):
        return _evaluate_store(store_path, model_path, cfg, out_dir, held_out_store, sweep or {})


def _reported(store: DatasetStore, held_out_store: str | None) -> tuple[list[Item], list[Item], list[Item]]:
    """(test items of the scenes the store trains or validates on, its test items of test-only
    scenes, the test items of ``held_out_store``)."""
    seen = seen_scenes(store_dataset(store))
    tests = _items(store, "test")
    test = [it for it in tests if scene_of(it) in seen]
    if not test:
        raise StoreError(f"{store.path!r} has no complete test items of a scene it trains on; give the dataset's "
                         "spaces a test_count >= 1 (the next run renders only the new items)")
    own = [it for it in tests if scene_of(it) not in seen]  # test-only scenes: held out
    return test, own, _items(DatasetStore(held_out_store), "test") if held_out_store else []


def _notes(held: list[Item], entries: list[Entry]) -> list[str]:
    """What a reader must know: no held-out items, models whose training stopped early."""
    missing = [] if held else ["no held-out items: the dataset has no test-only scene and evaluation.held_out_spaces "
                               "is empty"]
    return missing + [e.info.training.describe(e.method.name) for e in entries
                      if e.info.training is not None and e.info.training.stopped_early]


def _scored(test: list[Item], held: list[Item], entries: list[Entry], cfg: EvaluationConfig):
    """The main evaluation and the stability suite, with identical modes merged: (entries,
    per-item rows, stability rows, strips, identical groups, stress cases)."""
    methods = [e.method for e in entries]
    identical = IdenticalOutputs([m.name for m in methods])
    progress.emit("evaluate", 0, len(PHASES))
    per_item, strips = evaluate(test, methods, flip=cfg.flip, trim=cfg.trim, held_out=held, identical=identical)
    progress.emit("evaluate", 1, len(PHASES))
    cases = _cases(test[0], held, cfg) if cfg.stability.enabled else []
    inputs = {e.method.name for e in entries if e.info.family == "input"}
    stability = stability_matrix(methods, cases, cfg.trim, identical, _normal_errors(per_item, inputs))
    progress.emit("evaluate", 2, len(PHASES))
    groups = identical.groups()
    for s in strips:
        s.outputs = {n: v for n, v in s.outputs.items() if n in groups}
    return ([e for e in entries if e.method.name in groups], [r for r in per_item if r.method in groups],
            [r for r in stability if r.method in groups], strips, groups, cases)


def _evaluate_store(store_path: str, model_path: str | None, cfg: EvaluationConfig, out_dir: str,
                    held_out_store: str | None, sweep: dict[str, str]) -> tuple[str, str]:
    store = DatasetStore(store_path)
    test, own, extra = _reported(store, held_out_store)
    held = own + extra
    specs = cfg.models or ([ModelSpec(name=run_model_name(model_path), path=model_path)] if model_path else [])
    entries = select(available(specs, cfg.device, cfg.threads or 0), cfg.methods)
    entries, per_item, stability, strips, groups, cases = _scored(test, held, entries, cfg)
    timings, timing = _timing(entries, test[0], cfg)
    progress.emit("evaluate", 3, len(PHASES))

    infos = ([_item_info(it, False, store_path) for it in test] + [_item_info(it, True, store_path) for it in own]
             + [_item_info(it, True, str(held_out_store)) for it in extra])
    family = {e.method.name: e.info.family for e in entries}
    rows = aggregate(per_item, {(i.held_out, i.scene, i.index): i.noise_floor for i in infos}, timings,
                     noisy=next((n for n, f in family.items() if f == "input"), None),
                     references=[n for n, f in family.items() if f == "oidn"])
    trained = [e.method for e in entries if e.info.family == "model"]
    validation = _items(store, "validation") if sweep or len(trained) > 1 else []
    selection = []
    if sweep:
        selection = select_smallest(score_sweep(sweep, validation, test, cfg.trim), cfg.model_sweep.tolerance)
    choice = select_fastest(score_models(trained, validation, test, timings, cfg.trim)) if len(trained) > 1 else []
    progress.emit("evaluate", 4, len(PHASES))
    if cfg.strip_spp is not None:
        strips = [s for s in strips if s.spp == cfg.strip_spp] or strips
    report = EvaluationReport(
        store=store_path, model=specs[0].path if specs else None, models={s.name: s.path for s in specs},
        variant=str(store.attrs.get("variant")), items=infos, selection_items=[it.index for it in validation],
        host=timing.host, timing=timing, timings=timings,
        metrics=MetricSettings(trim=cfg.trim, flip_exposures=(cfg.flip.start_exposure, cfg.flip.stop_exposure,
                                                              cfg.flip.exposures), flip_ppd=cfg.flip.ppd),
        methods=[e.info.model_copy(update={"same_as": groups[e.method.name]}) for e in entries], results=rows,
        per_item=per_item, stress_cases=[StressCaseInfo(name=c.name, description=c.description, spp=c.spp)
                                         for c in cases],
        stability=stability, selection_tolerance=cfg.model_sweep.tolerance if selection else None,
        model_selection=selection, choice_tolerance=CHOICE_TOLERANCE if choice else None, model_choice=choice,
        notes=_notes(held, entries))
    report.failures = failure_lines(report)
    paths = write_report(report, strips, out_dir, cfg.crop_size)
    progress.emit("evaluate", len(PHASES), len(PHASES))
    return paths
