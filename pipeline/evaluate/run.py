"""The main evaluation: every method on every reported item at every total spp, scored per item
(``pipeline.score.loop.score``) into the report's per-item rows, with image strips of the first
items; ``pipeline.score.aggregate.aggregate`` makes the per (method, scene, spp) rows."""
from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from pipeline.evaluate.identical import IdenticalOutputs
from pipeline.report.page import Strip
from pipeline.score.loop import score
from pipeline.score.method import Method, scene_of
from pipeline.store.item import Item
from schemas.report import ItemResultRow
from schemas.run import FlipConfig


def _check(items: list[Item]) -> None:
    for item in items:
        if item.split == "train":
            raise ValueError(f"item {item.index} is a training item; evaluate held-out items only")


def evaluate(
    items: list[Item],
    methods: list[Method],
    spps: Sequence[int] | None = None,
    strip_items: int = 1,
    flip: FlipConfig = FlipConfig(),
    trim: float = 0.0,
    held_out: list[Item] | None = None,
    identical: IdenticalOutputs | None = None,
) -> tuple[list[ItemResultRow], list[Strip]]:
    """Score every method on ``items`` (test items) and ``held_out`` (items of scenes never
    trained on) at every total spp in ``spps`` (default: each item's ``total_spps``), every
    metric trimmed by ``trim``; ``identical`` observes every input's outputs.

    Returns one row per (item, spp, method), in that order, and a ``Strip`` per spp for the first
    ``strip_items`` test and held-out items. Non-finite outputs are counted in the rows and
    scored with those values replaced by 0."""
    held_out = held_out or []
    _check(items + held_out)
    rows: list[ItemResultRow] = []
    strips: list[Strip] = []
    for group, is_held_out in ((items, False), (held_out, True)):
        shown = {id(item) for item in group[:strip_items]}

        def observe(item: Item, spp: int, outputs: dict[str, np.ndarray], is_held_out: bool = is_held_out,
                    shown: set[int] = shown) -> None:
            if identical is not None:
                identical.observe(outputs)
            if id(item) in shown:
                strips.append(Strip(item.index, scene_of(item), is_held_out, spp, outputs, item.reference))

        rows += [ItemResultRow(method=s.method, item=s.item, scene=s.scene, held_out=is_held_out, spp=s.spp,
                               nonfinite=s.nonfinite, tiles=list(s.tiles) if s.tiles else None, **s.values)
                 for s in score(methods, group, trim=trim, flip=flip, spps=spps, observe=observe)]
    return rows, strips
