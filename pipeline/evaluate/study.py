"""Studies on a multi-scene dataset: models trained on chosen scenes with chosen settings, each
scored on the test items of chosen scenes (relMSE per scene and total spp, trimmed as the
reports are).

A study is a list of ``StudyRun`` (a name, a training config, the scenes it trains on, the
scenes it is scored on, the patch settings). Patch stores are extracted once per (scenes, patch
settings) and shared; a run's training resumes from its own directory, so an interrupted study
continues where it stopped. ``leave_one_out`` and ``ablation`` build the two studies the
results page reports.
"""
from __future__ import annotations

import hashlib
import json
import os
import time
from dataclasses import dataclass, field

import numpy as np

from pipeline.core import atomic
from pipeline.core.progress import emit
from pipeline.evaluate.metrics import relmse
from pipeline.patches.extract import extract_patches
from pipeline.store import DatasetStore
from pipeline.train.checkpoint import load_denoiser
from pipeline.train.loop import train
from schemas.run import SPLITS, PatchConfig, TrainingConfig


@dataclass(frozen=True)
class StudyRun:
    """One model of a study: trained with ``training`` on the train items of ``train_scenes``
    (patches by ``patches``), scored on the test items of ``test_scenes``."""

    name: str
    training: TrainingConfig
    train_scenes: tuple[str, ...]
    test_scenes: tuple[str, ...]
    patches: PatchConfig
    group: str = ""
    variant: str = ""
    seed: int = 0


@dataclass
class StudyResult:
    """A run's scores: scene -> total spp -> mean relMSE over the scene's test items."""

    run: StudyRun
    relmse: dict[str, dict[int, float]] = field(default_factory=dict)
    train_s: float = 0.0
    steps: int = 0

    def to_dict(self) -> dict:
        r = self.run
        return {"name": r.name, "group": r.group, "variant": r.variant, "seed": r.seed, "steps": self.steps,
                "train_scenes": list(r.train_scenes), "test_scenes": list(r.test_scenes), "train_s": self.train_s,
                "training": r.training.model_dump(mode="json"), "patches": r.patches.model_dump(mode="json"),
                "relmse": {s: {str(k): v for k, v in by.items()} for s, by in self.relmse.items()}}


def _by_scene(store: DatasetStore, split: str) -> dict[str, list[int]]:
    """Scene -> indices of the complete ``split`` items of that scene."""
    out: dict[str, list[int]] = {}
    for i in store.complete_items(split):
        out.setdefault(store.item_attrs(i).get("scene"), []).append(i)
    return out


def _of(by_scene: dict[str, list[int]], scenes: tuple[str, ...]) -> dict[str, list[int]]:
    return {s: by_scene.get(s, []) for s in scenes}


def _patch_store(store: DatasetStore, train: dict[str, list[int]], cfg: PatchConfig, cache_dir: str) -> str:
    """The patch store of the train items ``train`` (scene -> indices) under ``cfg`` (extracted once)."""
    scenes = tuple(train)
    key = hashlib.sha256(json.dumps([sorted(scenes), cfg.model_dump(mode="json"), store.attrs.get("fingerprint")],
                                    sort_keys=True).encode()).hexdigest()[:12]
    path = os.path.join(cache_dir, f"patches-{key}.zarr")
    if not os.path.exists(path):
        items = [i for ids in train.values() for i in ids]
        if not items:
            raise ValueError(f"no complete train items of {list(scenes)} in {store.path}")
        extract_patches((store.read_item(i) for i in items), cfg, path)
    return path


def score(model: str, store: DatasetStore, test: dict[str, list[int]], trim: float) -> dict[str, dict[int, float]]:
    """Scene -> total spp -> mean trimmed relMSE of ``model`` over the scene's test items."""
    denoiser = load_denoiser(model)
    out: dict[str, dict[int, float]] = {}
    for scene, indices in test.items():
        per_spp: dict[int, list[float]] = {}
        for i in indices:
            item = store.read_item(i)
            for spp in item.total_spps:
                per_spp.setdefault(spp, []).append(relmse(denoiser.denoise(item.buffers(spp)), item.reference, trim))
        out[scene] = {spp: float(np.mean(v)) for spp, v in per_spp.items()}
    return out


def run_study(store_path: str, runs: list[StudyRun], out_dir: str, trim: float = 0.001) -> list[StudyResult]:
    """Train (or resume) and score every run, validating on the validation items of its training
    scenes; writes ``out_dir/study.json`` after each run."""
    store = DatasetStore(store_path)
    os.makedirs(out_dir, exist_ok=True)
    split = {name: _by_scene(store, name) for name in SPLITS}
    results = []
    for n, run in enumerate(runs):
        emit("study", n, len(runs))
        patches = _patch_store(store, _of(split["train"], run.train_scenes), run.patches, out_dir)
        validation = [store.read_item(i) for ids in _of(split["validation"], run.train_scenes).values()
                      for i in ids]  # of the training scenes only: nothing is selected on a scene left out
        start = time.monotonic()
        model = train(patches, run.training, os.path.join(out_dir, run.name), validation=validation or None,
                      progress=lambda step, _loss, total=run.training.total_steps: emit("train", step, total))
        summary = load_denoiser(model).extra
        results.append(StudyResult(run, score(model, store, _of(split["test"], run.test_scenes), trim),
                                   train_s=round(float(summary.get("total_s", time.monotonic() - start)), 1),
                                   steps=int(summary.get("steps", run.training.total_steps))))
        atomic.write_text(os.path.join(out_dir, "study.json"), json.dumps([r.to_dict() for r in results], indent=1))
    emit("study", len(runs), len(runs))
    return results


def trained_scenes(store: DatasetStore) -> tuple[str, ...]:
    """Scenes with train items, in dataset order."""
    return tuple(s["scene"] for s in store.attrs.get("spaces", []) if s.get("train_count"))


def leave_one_out(store: DatasetStore, training: TrainingConfig, patches: PatchConfig) -> list[StudyRun]:
    """One run per trained scene: trained on every other trained scene, scored on it."""
    scenes = trained_scenes(store)
    return [StudyRun(f"loso-{s}", training, tuple(x for x in scenes if x != s), (s,), patches, group="loso",
                     variant=s) for s in scenes]


def ablation(store: DatasetStore, training: TrainingConfig, patches: PatchConfig,
             variants: dict[str, dict], seeds: int = 2) -> list[StudyRun]:
    """Every variant (name -> changes to ``training``, or ``{"patches": {...}}`` changes to the
    patch settings) with ``seeds`` training seeds, trained on every trained scene and scored on
    their test items."""
    scenes = trained_scenes(store)
    runs = []
    for name, change in variants.items():
        change = dict(change)
        patch_cfg = patches.model_copy(update=change.pop("patches", {}))
        for seed in range(seeds):
            cfg = training.model_copy(update={**change, "seed": training.seed + seed})
            runs.append(StudyRun(f"ablation-{name}-s{seed}", TrainingConfig.model_validate(cfg.model_dump()), scenes,
                                 scenes, patch_cfg, group="ablation", variant=name, seed=seed))
    return runs
