"""The one scoring loop: every method on every item at every total spp, each output measured
against the item's reference. Training validation, the evaluation, the model-size sweep and the
studies all score through ``score``; ``pipeline.score.aggregate`` reduces its rows."""
from __future__ import annotations

from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass

import numpy as np

from pipeline.score.floor import corrected_map, reference_variance
from pipeline.score.method import Method, finite, method_inputs, scene_of
from pipeline.score.metrics import METRICS, measure, relative_squared_error, relmse_map, tile_means, trim_keep
from pipeline.store.item import Item
from schemas.run import FlipConfig

#: ``observe(item, spp, outputs)``: one input's raw outputs, method name -> (H, W, 3), in method order.
Observer = Callable[[Item, int, dict[str, np.ndarray]], None]
#: Tiles per side of the grid whose relMSEs are the paired comparison's units within an item.
TILE_GRID = 4


@dataclass(frozen=True)
class ItemScore:
    """One method on one item at one total spp: ``values`` metric name -> value (with
    ``bias_relmse`` and ``variance_relmse`` for a method with a kernel split, ``relmse_corrected``
    where the item's reference has a floor, ``pipeline.score.floor``); ``tiles``: relMSE per tile
    of a ``TILE_GRID`` x ``TILE_GRID`` grid over the pixels the trimmed relMSE keeps (with relMSE
    scored); ``nonfinite``: NaN/inf values in its output, which the metrics saw as 0."""

    method: str
    item: int
    scene: str
    spp: int
    values: dict[str, float]
    nonfinite: int
    tiles: tuple[float, ...] | None = None


def _relmse_parts(out: np.ndarray, reference: np.ndarray, variance: np.ndarray | None, trim: float
                  ) -> tuple[tuple[float, ...], float | None]:
    """(per-tile relMSE, floor-corrected relMSE or None) of finite ``out`` (H, W, 3), both over
    the pixels the trimmed relMSE keeps; ``variance``: the reference's (H, W, 3) or None."""
    error = relmse_map(out, reference)
    keep = trim_keep(error, trim)
    corrected = None if variance is None else float(corrected_map(out, reference, variance)[keep].mean())
    return tuple(tile_means(error, keep, TILE_GRID)), corrected


def _measured(method: Method, item: Item, spp: int, metrics: Sequence[str], trim: float, flip: FlipConfig,
              variance: np.ndarray | None) -> tuple[np.ndarray, ItemScore]:
    buffers = method_inputs(method, item, spp)
    out = np.asarray(method.fn(buffers))
    reference = item.reference
    if out.shape != reference.shape:
        raise ValueError(f"method {method.name!r} returned shape {out.shape}, expected {reference.shape}")
    values = measure(finite(out), reference, metrics, trim, flip)
    tiles = None
    if "relmse" in metrics:
        tiles, corrected = _relmse_parts(finite(out), reference, variance, trim)
        if corrected is not None:
            values["relmse_corrected"] = corrected
    parts = method.split(buffers, reference) if method.split is not None else None
    if parts is not None:
        filtered = finite(parts.filtered_reference)
        values["bias_relmse"] = relative_squared_error(filtered - reference, reference, trim)
        values["variance_relmse"] = relative_squared_error(finite(parts.output) - filtered, reference, trim)
    nonfinite = int(np.count_nonzero(~np.isfinite(out)))
    return out, ItemScore(method.name, item.index, scene_of(item), spp, values, nonfinite, tiles)


def score(methods: Sequence[Method], items: Iterable[Item], *, metrics: Sequence[str] = tuple(METRICS),
          trim: float = 0.0, flip: FlipConfig = FlipConfig(), spps: Sequence[int] | None = None,
          observe: Observer | None = None) -> list[ItemScore]:
    """Run every method once on every item at every total spp in ``spps`` (default: each item's
    ``total_spps``) and measure ``metrics`` (``METRICS`` names) of its output, non-finite values
    zeroed, against ``item.reference``, trimmed by ``trim``. Returns one row per (item, spp,
    method), in that order; ``observe`` sees each input's outputs."""
    names = [m.name for m in methods]
    if len(set(names)) != len(names):
        raise ValueError(f"method names must be unique, got {names}")
    rows: list[ItemScore] = []
    for item in items:
        if item.reference is None:
            raise ValueError(f"item {item.index} has no reference")
        variance = reference_variance(item)
        for spp in sorted(spps if spps is not None else item.total_spps):
            outputs = {}
            for method in methods:
                outputs[method.name], row = _measured(method, item, spp, metrics, trim, flip, variance)
                rows.append(row)
            if observe is not None:
                observe(item, spp, outputs)
    return rows
