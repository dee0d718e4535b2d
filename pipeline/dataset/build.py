"""Compose sampling, pruning, scenes, rendering and the store into dataset items.

Each item is rendered by one call of ``render_item`` and written whole, so any worker may render
any item, in any order, again after a crash, with identical results: its perturbation is the
first of the space's samples for its local number that passes the space's pruning rules (the
attempt number and the rejections are recorded with it).
"""
from __future__ import annotations

import logging
from collections.abc import Callable, Collection, Iterable, Iterator
from importlib import metadata

from pipeline.core import progress
from pipeline.core.variant import select_variant
from pipeline.dataset.plan import (
    PlannedItem,
    plan_items,
    render_fingerprint,
    space_fingerprint,
    space_of,
    space_records,
)
from pipeline.perturb import render_seeds
from pipeline.references.item import inline_reference_spp, render_item_reference
from pipeline.render.ladder import render_ladder
from pipeline.render.pruning import sample_valid_perturbation
from pipeline.render.scene import RENDER_LOCK, render_scene
from pipeline.store import DatasetStore, StoreError
from pipeline.store.lock import store_lock
from schemas.run import SPLITS, DatasetConfig, Split

#: Runs ``render_item`` for each of the items given, yielding as each one is done (any order).
ItemRunner = Callable[[str, DatasetConfig, list[PlannedItem]], Iterable[object]]
log = logging.getLogger(__name__)


def _versions() -> dict[str, str]:
    out = {}
    for pkg in ("mc-denoise-pipeline", "mitsuba", "drjit", "usd-core", "zarr", "numpy"):
        try:
            out[pkg] = metadata.version(pkg)
        except metadata.PackageNotFoundError:
            out[pkg] = "unknown"
    return out


def _check_spaces(path: str, stored: list[dict], wanted: list[dict]) -> None:
    """StoreError unless the store's spaces are the first of ``wanted``, unchanged."""
    for k, (old, new) in enumerate(zip(stored, wanted)):
        if old != new:
            raise StoreError(
                f"store {path!r} holds items of another space at dataset.spaces.{k} ({old['scene']}, fingerprint "
                f"{old['fingerprint']}, counts {[old[f'{s}_count'] for s in SPLITS]}) than the config gives "
                f"({new['scene']}, {new['fingerprint']}, {[new[f'{s}_count'] for s in SPLITS]}); a store only grows "
                "by appending spaces: restore that entry, or render into another store (another run name)")
    if len(wanted) < len(stored):
        raise StoreError(f"store {path!r} holds {len(stored)} spaces, the config gives {len(wanted)}; a store only "
                         "grows by appending spaces: list them all again, or render into another store")


def open_store(path: str, cfg: DatasetConfig) -> DatasetStore:
    """Create the store for ``cfg`` at ``path``, or reopen one made with the same render settings
    whose spaces are the first of ``cfg.spaces`` (appended spaces are recorded); holds the
    store's writer lock (``pipeline.store.lock``) while it writes."""
    with store_lock(path):
        return _open_store(path, cfg)


def _open_store(path: str, cfg: DatasetConfig) -> DatasetStore:
    spaces = space_records(cfg)
    store = DatasetStore.create(path, {
        "fingerprint": render_fingerprint(cfg),
        "render": cfg.render.model_dump(mode="json"),
        "ladder": list(cfg.render.spp_ladder),
        "resolution": [cfg.render.height, cfg.render.width],
        "variant": select_variant(),
        "versions": _versions(),
        "spaces": [],
    })
    _check_spaces(path, list(store.attrs.get("spaces", [])), spaces)
    if store.attrs.get("spaces") != spaces:
        store.update_attrs({"spaces": spaces, "scenes": sorted({s["scene"] for s in spaces}),
                            "dataset": cfg.model_dump(mode="json")})
    return store


def missing_items(store: DatasetStore, cfg: DatasetConfig) -> list[PlannedItem]:
    """Planned items the store does not hold complete and verified (reads every complete item;
    one that fails verification is logged with the reason and rendered again)."""
    bad = store.bad_items()
    for index, reason in bad.items():
        log.warning("%s: item %d fails verification (%s); rendering it again", store.path, index, reason)
    done = set(store.complete_items()) - set(bad)
    return [item for item in plan_items(cfg) if item.index not in done]


def render_item(store_path: str, cfg: DatasetConfig, item: PlannedItem) -> dict:
    """Render ``item`` (both halves over the ladder, and its reference as ``cfg.render.reference``
    asks: path traced at a fixed or adaptive spp, or NFOR-style for training items) into the
    store. A complete item is left as it is. Returns its attrs."""
    store = DatasetStore(store_path)
    if store.is_complete(item.index):
        return store.item_attrs(item.index) or {}
    space = space_of(cfg, item.space)
    ladder = list(cfg.render.spp_ladder)
    seed_ladder, seed_ref = render_seeds(space.seed, item.local, 2)
    with RENDER_LOCK:
        scene, conv = render_scene(space, cfg.render)
        pert, pruning = sample_valid_perturbation(space, item.local, scene)
        inline_spp = inline_reference_spp(cfg.render, item.split)
        result = render_ladder(scene, ladder, seed_ladder, inline_spp)
        inline = (result.reference, result.nonfinite.pop("reference", 0)) if inline_spp else None
        top = tuple(result.halves[h]["color"][-1] for h in ("A", "B"))
        ref = render_item_reference(scene, space, cfg.render, pert, item.split, seed_ref, inline, top)
    attrs = {
        "index": item.index,
        "split": item.split,
        "scene": space.scene,
        "space": item.space,
        "space_fingerprint": space_fingerprint(space),
        "local_index": item.local,
        "perturbation": pert.model_dump(mode="json"),
        "pruning": pruning.model_dump(mode="json"),
        "ladder": ladder,
        "seeds": {"ladder": seed_ladder, "reference": seed_ref},
        "reference": ref.attrs,
        "nonfinite": {**result.nonfinite, **({"reference": ref.nonfinite} if ref.nonfinite else {})},
        "timings_s": {"ladder": round(result.seconds, 4), "reference": round(ref.seconds, 4)},
        "variant": select_variant(),
    }
    stage = getattr(conv, "stage_record", None)
    if stage:
        attrs["stage"] = stage
    store.write_item(item.index, result.packed, ref.image, attrs)
    return attrs


def serial(store_path: str, cfg: DatasetConfig, items: list[PlannedItem]) -> Iterator[dict]:
    """Render the items one after another in this process."""
    for item in items:
        yield render_item(store_path, cfg, item)


def build_dataset(path: str, cfg: DatasetConfig, run: ItemRunner = serial,
                  splits: Collection[Split] = SPLITS) -> str:
    """Render every missing item of ``cfg`` in ``splits`` (default: all) into the store at
    ``path`` with ``run`` (default: one after another here; the generate-dataset flow passes
    Prefect tasks); resumes, and a later build with more splits renders only what is missing.
    Emits ``render`` progress events over the items of ``splits``. Holds the store's writer
    lock throughout: a second build of the same store at the same time is refused (StoreError
    naming the holder)."""
    with store_lock(path):
        store = open_store(path, cfg)
        todo = [item for item in missing_items(store, cfg) if item.split in splits]
        total = sum(item.split in splits for item in plan_items(cfg))
        done = total - len(todo)
        progress.emit("render", done, total)
        for _ in run(path, cfg, todo):
            done += 1
            progress.emit("render", done, total)
    return path
