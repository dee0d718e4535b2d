"""Which items a dataset has: every space's items, numbered space by space, split by split.

Item ``index`` is the store key (global); ``local`` is the item's number within its space, which
is all sampling and seeding use, so an item's content depends only on (space, local) and never on
the spaces before it. Fingerprints tell whether a store holds items of these spaces.
"""
from __future__ import annotations

import hashlib
import json
from dataclasses import dataclass

from pydantic import BaseModel

from schemas.render import Since
from schemas.run import SPLITS, DatasetConfig, Split
from schemas.spec import PerturbationSpace


@dataclass(frozen=True)
class PlannedItem:
    """One item of a dataset: ``index`` (store key), ``split``, ``space`` (position in
    ``DatasetConfig.spaces``) and ``local`` (its number within that space)."""

    index: int
    split: Split
    space: int
    local: int


def _digest(doc: object) -> str:
    return hashlib.sha256(json.dumps(doc, sort_keys=True).encode()).hexdigest()[:16]


def space_of(cfg: DatasetConfig, position: int) -> PerturbationSpace:
    """The loaded perturbation space at ``position`` of ``cfg.spaces``."""
    space = cfg.spaces[position].space
    if not isinstance(space, PerturbationSpace):
        raise TypeError(f"dataset.spaces.{position}.space is still a path ({space!r}); load the config with "
                        "schemas.io.load, which resolves it")
    return space


def space_fingerprint(space: PerturbationSpace) -> str:
    """Hash of everything in a space that determines its items."""
    return _digest(space.model_dump(mode="json"))


def _fingerprinted(settings: BaseModel, dump: dict) -> dict:
    """``dump`` (of ``settings``) without the fields marked ``Since`` that are at their default,
    at any depth (``schemas.render.Since``)."""
    for name, field in type(settings).model_fields.items():
        value = getattr(settings, name)
        if isinstance(value, BaseModel):
            _fingerprinted(value, dump[name])
        elif any(isinstance(m, Since) for m in field.metadata) and value == field.default:
            del dump[name]
    return dump


def render_fingerprint(cfg: DatasetConfig) -> str:
    """Hash of the render settings: every item of a store shares them. A setting added later
    counts only away from its default, how the stores before it were rendered."""
    return _digest(_fingerprinted(cfg.render, cfg.render.model_dump(mode="json")))


# With NFOR-style training references, these settings shape only validation and test references.
EVALUATION_REFERENCE_FIELDS = ("rel_mse_threshold", "max_spp", "probe_resolution", "input_fraction",
                              "validation_fraction", "validation_max_spp")


def training_fingerprint(cfg: DatasetConfig) -> str:
    """Hash of the render settings training items depend on: :func:`render_fingerprint`'s, less
    the fields that shape only validation and test references (with ``reference.kind`` ``nfor``), so a
    model card still describes its training data after its evaluation references change."""
    dump = _fingerprinted(cfg.render, cfg.render.model_dump(mode="json"))
    if cfg.render.reference.kind == "nfor":
        dump["reference_spp"] = None
        for name in EVALUATION_REFERENCE_FIELDS:
            dump["reference"].pop(name, None)
    return _digest(dump)


def training_records(cfg: DatasetConfig) -> list[dict]:
    """:func:`space_records` less the test counts: per space, what training and selection see."""
    return [{k: v for k, v in r.items() if k != "test_count"} for r in space_records(cfg)]


def space_records(cfg: DatasetConfig) -> list[dict]:
    """Per space, what the store records of it: scene, fingerprint and counts per split."""
    return [{"scene": space_of(cfg, k).scene, "fingerprint": space_fingerprint(space_of(cfg, k)),
             **{f"{s}_count": entry.count(s) for s in SPLITS}} for k, entry in enumerate(cfg.spaces)]


def plan_items(cfg: DatasetConfig) -> list[PlannedItem]:
    """Every item of the dataset, in index order."""
    items, index = [], 0
    for k, entry in enumerate(cfg.spaces):
        local = 0
        for split in SPLITS:
            for _ in range(entry.count(split)):
                items.append(PlannedItem(index, split, k, local))
                index += 1
                local += 1
    return items


def planned_splits(store_attrs: dict) -> dict[int, Split]:
    """Item index -> split of every item the spaces recorded in a store's attributes plan
    (numbered as ``plan_items`` numbers them; empty when none are recorded)."""
    out: dict[int, Split] = {}
    for record in store_attrs.get("spaces", []):
        for split in SPLITS:
            for _ in range(int(record.get(f"{split}_count", 0))):
                out[len(out)] = split
    return out


def planned_count(store_attrs: dict) -> int:
    """How many items the spaces recorded in a store's attributes plan (0 when none)."""
    return len(planned_splits(store_attrs))
