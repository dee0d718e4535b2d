"""The compositions of stages, each written once; what runs each stage call is a ``Steps``.

The flows run them with Prefect tasks as their steps (``pipeline.flows.evaluation.TASKS``); the
serial path (``SERIAL``: every step one after another in this process) serves the studies, the
benchmarks and tests, so no second copy of a composition exists to drift from the flows'.

- ``evaluate_run``: the held-out items (rendered once into a cache store beside the store), the
  model-size sweep's models (trained on the run's patches), then the scoring step
  (``pipeline.evaluate.stage.evaluate_store``) and its report.
- ``run_study``: per study run, its patches (extracted once per scenes and settings), its model
  (trained, or resumed, validated on its training scenes' validation items), then its scores.
"""
from __future__ import annotations

import hashlib
import json
import os
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass

from pipeline.core import atomic, progress
from pipeline.dataset import build_dataset
from pipeline.evaluate.heldout import held_out_dataset, held_out_store_path, store_dataset
from pipeline.evaluate.heldout_spaces import held_out_spaces
from pipeline.evaluate.stage import SWEEP_DIR, evaluate_store
from pipeline.evaluate.study import StudyResult, StudyRun, items_by_scene, study_scores
from pipeline.evaluate.sweep import sweep_configs
from pipeline.patches.extract import extract_store
from pipeline.store import DatasetStore
from pipeline.train.checkpoint import read_checkpoint
from pipeline.train.loop import train
from pipeline.train.validate import Validation
from schemas.run import DatasetConfig, EvaluationConfig, ModelSweepConfig, PatchConfig, TrainingConfig

#: ``render(store path, dataset, kind)`` -> the store's path, every missing item rendered;
#: ``kind`` names the items in task names ('item', 'held-out').
Render = Callable[[str, DatasetConfig, str], str]
#: ``extract(store path, patch settings, out path, scenes)`` -> the patch store of the store's
#: training items (of ``scenes`` only, unless None).
Extract = Callable[[str, PatchConfig, str, Sequence[str] | None], str]
#: ``train(patch store, config, out dir, name, validation)`` -> the model's checkpoint path.
Train = Callable[[str, TrainingConfig, str, str, Validation], str]
#: ``score(store, model, evaluation, out dir, held-out store, sweep)`` -> (report html, json).
Score = Callable[[str, str | None, EvaluationConfig, str, str | None, dict[str, str]], tuple[str, str]]


@dataclass(frozen=True)
class Steps:
    """What runs each stage call of a composition."""

    render: Render
    extract: Extract
    train: Train
    score: Score


def _render(path: str, cfg: DatasetConfig, kind: str) -> str:
    return build_dataset(path, cfg)


def _extract(store: str, cfg: PatchConfig, out: str, scenes: Sequence[str] | None) -> str:
    return extract_store(DatasetStore(store), cfg, out, lambda done, total: progress.emit("patches", done, total),
                         scenes=scenes)["path"]


def _train(patch_store: str, cfg: TrainingConfig, out_dir: str, name: str, validation: Validation) -> str:
    model = train(patch_store, cfg, out_dir, validation=validation,
                  progress=lambda step, _loss: progress.emit(name, step, cfg.total_steps))
    extra = read_checkpoint(model)["extra"]
    if extra.get("stopped_by") not in (None, "steps"):  # the bar's last line says why it stopped short
        progress.emit(f"{name} (stopped by {extra['stopped_by'].replace('_', ' ')})", extra["steps"],
                      cfg.total_steps)
    return model


def _score(store: str, model: str | None, cfg: EvaluationConfig, out_dir: str, held_out: str | None,
           sweep: dict[str, str]) -> tuple[str, str]:
    return evaluate_store(store, model, cfg, out_dir, held_out_store=held_out, sweep=sweep)


#: Every step in this process, one after another.
SERIAL = Steps(render=_render, extract=_extract, train=_train, score=_score)


def held_out_store(store_path: str, cfg: EvaluationConfig, steps: Steps) -> str | None:
    """The store of the held-out items beyond the store's own (rendered where missing), None
    without any."""
    store = DatasetStore(store_path)
    spaces = held_out_spaces(cfg, store_dataset(store))
    if not spaces:
        return None
    dataset = held_out_dataset(store, spaces, cfg.held_out_count)
    return steps.render(held_out_store_path(store_path, dataset), dataset, "held-out")


def train_sweep(training: TrainingConfig, grid: ModelSweepConfig, patch_store: str, out_dir: str, steps: Steps
                ) -> dict[str, str]:
    """Name -> checkpoint of every model of the size sweep, trained on ``patch_store`` into
    ``out_dir/sweep/NAME`` (none when the sweep is disabled)."""
    if not grid.enabled:
        return {}
    if not os.path.exists(patch_store):
        raise FileNotFoundError(f"evaluation.model_sweep is enabled but the run has no patch store at "
                                f"{patch_store!r}; run the extract-patches flow first, or disable the sweep")
    return {name: steps.train(patch_store, cfg, os.path.join(out_dir, SWEEP_DIR, name), f"train-sweep-{name}", None)
            for name, cfg in sweep_configs(training, grid).items()}


def evaluate_run(store_path: str, model_path: str | None, cfg: EvaluationConfig, out_dir: str,
                 training: TrainingConfig, patch_store: str, steps: Steps = SERIAL) -> tuple[str, str]:
    """Render the held-out items, train the sweep's models (on ``patch_store`` with
    ``training``'s settings), then score ``model_path`` and every selected method on the store's
    test items; returns the (html, json) report paths."""
    held_out = held_out_store(store_path, cfg, steps)
    sweep = train_sweep(training, cfg.model_sweep, patch_store, out_dir, steps)
    return steps.score(store_path, model_path, cfg, out_dir, held_out, sweep)


def _patch_path(store: DatasetStore, scenes: Sequence[str], cfg: PatchConfig, out_dir: str) -> str:
    """Where the patch store of ``scenes``' training items under ``cfg`` lives (one per key)."""
    key = hashlib.sha256(json.dumps([sorted(scenes), cfg.model_dump(mode="json"), store.attrs.get("fingerprint")],
                                    sort_keys=True).encode()).hexdigest()[:12]
    return os.path.join(out_dir, f"patches-{key}.zarr")


def _study_run(store: DatasetStore, run: StudyRun, out_dir: str, trim: float, metrics: Sequence[str],
               steps: Steps) -> StudyResult:
    validation = items_by_scene(store, "validation", run.train_scenes)  # nothing selected on a scene left out
    if not items_by_scene(store, "train", run.train_scenes):
        raise ValueError(f"no complete train items of {list(run.train_scenes)} in {store.path}")
    patches = steps.extract(store.path, run.patches, _patch_path(store, run.train_scenes, run.patches, out_dir),
                            run.train_scenes)
    start = time.monotonic()
    model = steps.train(patches, run.training, os.path.join(out_dir, run.name), "train",
                        [store.read_item(i) for i in validation] or None)
    summary = read_checkpoint(model)["extra"]
    return StudyResult(run, study_scores(model, store, run.test_scenes, trim, metrics),
                       train_s=round(float(summary.get("total_s", time.monotonic() - start)), 1),
                       steps=int(summary.get("steps", run.training.total_steps)))


def run_study(store_path: str, runs: list[StudyRun], out_dir: str, trim: float = 0.001,
              metrics: Sequence[str] = ("relmse",), steps: Steps = SERIAL) -> list[StudyResult]:
    """Train (or resume) and score every run, validating on the validation items of its training
    scenes; writes ``out_dir/study.json`` after each run."""
    store = DatasetStore(store_path)
    os.makedirs(out_dir, exist_ok=True)
    results = []
    for n, run in enumerate(runs):
        progress.emit("study", n, len(runs))
        results.append(_study_run(store, run, out_dir, trim, metrics, steps))
        atomic.write_text(os.path.join(out_dir, "study.json"), json.dumps([r.to_dict() for r in results], indent=1))
    progress.emit("study", len(runs), len(runs))
    return results
