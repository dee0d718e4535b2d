"""Compose sampling, scenes, rendering and the store into dataset items.

Items 0..train_count-1 are training items, the next validation_count validation items. Each item
is rendered by one call of ``render_item`` and written whole, so any worker may render any item,
in any order, again after a crash, with identical results.
"""
from __future__ import annotations

import hashlib
import json
import threading
from importlib import metadata

from pipeline.core import progress
from pipeline.core.variant import select_variant
from pipeline.perturb import render_seeds, sample_perturbation
from pipeline.references.item import inline_reference_spp, render_item_reference
from pipeline.render.ladder import render_ladder
from pipeline.store import DatasetStore
from schemas.run import DatasetConfig
from schemas.spec import PerturbationSpace

#: Mitsuba scenes are not thread-safe to re-parameterise: one render at a time per process.
RENDER_LOCK = threading.Lock()
_SCENE_CACHE: dict[tuple, tuple] = {}


def _space(cfg: DatasetConfig) -> PerturbationSpace:
    if not isinstance(cfg.space, PerturbationSpace):
        raise TypeError("DatasetConfig.space must be loaded (schemas.io.load resolves paths)")
    return cfg.space


def fingerprint(cfg: DatasetConfig) -> str:
    """Hash of everything that determines the store's contents."""
    doc = cfg.model_dump(mode="json")
    return hashlib.sha256(json.dumps(doc, sort_keys=True).encode()).hexdigest()[:16]


def plan_items(cfg: DatasetConfig) -> list[tuple[int, str]]:
    """(index, split) of every item of the dataset."""
    n_train = cfg.train_count
    return [(i, "train" if i < n_train else "validation") for i in range(n_train + cfg.validation_count)]


def _versions() -> dict[str, str]:
    out = {}
    for pkg in ("mc-denoise-pipeline", "mitsuba", "drjit", "usd-core", "zarr", "numpy"):
        try:
            out[pkg] = metadata.version(pkg)
        except metadata.PackageNotFoundError:
            out[pkg] = "unknown"
    return out


def open_store(path: str, cfg: DatasetConfig) -> DatasetStore:
    """Create the store for ``cfg`` at ``path`` or reopen it (same fingerprint only)."""
    space = _space(cfg)
    return DatasetStore.create(path, {
        "fingerprint": fingerprint(cfg),
        "scene": space.scene,
        "dataset": cfg.model_dump(mode="json"),
        "ladder": list(cfg.render.spp_ladder),
        "resolution": [cfg.render.height, cfg.render.width],
        "variant": select_variant(),
        "versions": _versions(),
    })


def missing_items(store: DatasetStore, cfg: DatasetConfig) -> list[tuple[int, str]]:
    done = set(store.complete_items())
    return [(i, s) for i, s in plan_items(cfg) if i not in done]


def _scene_for(space: PerturbationSpace, cfg: DatasetConfig):
    from pipeline.render.channels import INTEGRATOR_NAME
    from pipeline.render.integrator import register
    from pipeline.scenes import build_scene, load_scene

    key = (space.scene, cfg.render.width, cfg.render.height, cfg.render.max_depth)
    if key not in _SCENE_CACHE:
        select_variant()
        register()
        conv = load_scene(space.scene)
        scene = build_scene(conv, cfg.render.width, cfg.render.height,
                            {"type": INTEGRATOR_NAME, "max_depth": cfg.render.max_depth})
        _SCENE_CACHE[key] = (scene, conv)
    return _SCENE_CACHE[key]


def render_item(store_path: str, cfg: DatasetConfig, index: int, split: str) -> dict:
    """Render item ``index`` (both halves over the ladder, and its reference as
    ``cfg.render.reference`` asks: path traced at a fixed or adaptive spp, or NFOR-style for
    training items) into the store. A complete item is left as it is. Returns its attrs."""
    from pipeline.scenes import apply_perturbation

    store = DatasetStore(store_path)
    if store.is_complete(index):
        return store.item_attrs(index) or {}
    space = _space(cfg)
    pert = sample_perturbation(space, index)
    ladder = list(cfg.render.spp_ladder)
    seed_ladder, seed_ref = render_seeds(space.seed, index, 2)
    with RENDER_LOCK:
        scene, _ = _scene_for(space, cfg)
        apply_perturbation(scene, pert)
        inline_spp = inline_reference_spp(cfg.render, split)
        result = render_ladder(scene, ladder, seed_ladder, inline_spp)
        inline = (result.reference, result.nonfinite.pop("reference", 0)) if inline_spp else None
        ref = render_item_reference(scene, space, cfg.render, index, split, seed_ref, inline)
    attrs = {
        "index": index,
        "split": split,
        "scene": space.scene,
        "perturbation": pert.model_dump(mode="json"),
        "ladder": ladder,
        "seeds": {"ladder": seed_ladder, "reference": seed_ref},
        "reference": ref.attrs,
        "nonfinite": {**result.nonfinite, **({"reference": ref.nonfinite} if ref.nonfinite else {})},
        "timings_s": {"ladder": round(result.seconds, 4), "reference": round(ref.seconds, 4)},
        "variant": select_variant(),
    }
    store.write_item(index, result.packed, ref.image, attrs)
    return attrs


def build_dataset(path: str, cfg: DatasetConfig) -> str:
    """Render every missing item of ``cfg`` into the store at ``path``, serially; resumes."""
    store = open_store(path, cfg)
    todo = missing_items(store, cfg)
    total = len(plan_items(cfg))
    done = total - len(todo)
    progress.emit("render", done, total)
    for index, split in todo:
        render_item(path, cfg, index, split)
        done += 1
        progress.emit("render", done, total)
    return path
