"""The evaluation stage: held-out items of a store, the noisy input and a trained model,
every total spp, written as an HTML + JSON report."""
from __future__ import annotations

from pipeline import progress
from pipeline.evaluate.methods import NOISY, Method
from pipeline.evaluate.report import write_report
from pipeline.evaluate.run import evaluate
from pipeline.store import DatasetStore, StoreError
from pipeline.train.checkpoint import load_denoiser
from schemas.report import EvaluationReport
from schemas.run import EvaluationConfig


def evaluate_store(store_path: str, model_path: str, cfg: EvaluationConfig, out_dir: str) -> tuple[str, str]:
    """Evaluate ``model_path`` and the noisy input on the store's validation items; returns the
    (html, json) report paths."""
    store = DatasetStore(store_path)
    indices = store.complete_items("validation")
    if not indices:
        raise StoreError(f"{store_path!r} has no complete validation items to evaluate on")
    items = [store.read_item(i) for i in indices]
    denoiser = load_denoiser(model_path)
    methods = [NOISY, Method("kpcn", denoiser.denoise)]
    progress.emit("evaluate", 0, 1)
    rows, strips = evaluate(items, methods, repeats=cfg.timing_repeats)
    if cfg.strip_spp is not None:
        strips = [s for s in strips if s.spp == cfg.strip_spp] or strips
    report = EvaluationReport(store=store_path, model=model_path, variant=str(store.attrs.get("variant")),
                              items=indices, results=rows)
    paths = write_report(report, strips, out_dir)
    progress.emit("evaluate", 1, 1)
    return paths
