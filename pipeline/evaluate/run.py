"""The main evaluation: every method on every reported item at every total spp, scored per item,
then aggregated per (method, scene, spp) with the spread over items and the reference noise floor.
"""
from __future__ import annotations

from collections import defaultdict
from collections.abc import Callable, Mapping
from dataclasses import dataclass, fields

import numpy as np
from scipy.stats import bootstrap

from pipeline.evaluate.identical import IdenticalOutputs
from pipeline.evaluate.methods import Buffers, Method, method_inputs
from pipeline.evaluate.metrics import Scores, relative_squared_error, score
from pipeline.store.item import Item
from schemas.report import ALL_SCENES, ItemResultRow, ResultRow
from schemas.run import FlipConfig

#: Bootstrap of the mean relMSE over items: resamples, confidence level, seed.
BOOTSTRAP_RESAMPLES, CONFIDENCE, BOOTSTRAP_SEED = 2000, 0.9, 0


@dataclass(frozen=True)
class KernelSplit:
    """A kernel predictor on one input, (H, W, 3) linear: its ``output`` K*x and its kernels
    applied to the reference, ``filtered_reference`` K*y."""

    output: np.ndarray
    filtered_reference: np.ndarray


#: ``split(buffers, reference)``: the ``KernelSplit`` of a kernel predictor, or None where it has none.
Split = Callable[[Buffers, np.ndarray], KernelSplit | None]


@dataclass
class Strip:
    """One item at one total spp, for a report strip. ``outputs``: method name -> (H, W, 3) raw
    output (non-finite values kept), in method order; ``relmse``: method name -> relMSE;
    ``reference``: (H, W, 3). All linear HDR."""

    item: int
    scene: str
    held_out: bool
    spp: int
    outputs: dict[str, np.ndarray]
    relmse: dict[str, float]
    reference: np.ndarray


def finite(img: np.ndarray) -> np.ndarray:
    """``img`` with NaN and +-inf replaced by 0 (a copy only where needed)."""
    img = np.asarray(img)
    return img if np.isfinite(img).all() else np.nan_to_num(img, nan=0.0, posinf=0.0, neginf=0.0)


def scene_of(item: Item) -> str:
    """``item.attrs['scene']``, 'unknown' if absent."""
    return str(item.attrs.get("scene", "unknown"))


def _check(items: list[Item], methods: list[Method]) -> None:
    names = [m.name for m in methods]
    if len(set(names)) != len(names):
        raise ValueError(f"method names must be unique, got {names}")
    for item in items:
        if item.split == "train":
            raise ValueError(f"item {item.index} is a training item; evaluate held-out items only")
        if item.reference is None:
            raise ValueError(f"item {item.index} has no reference")


def _score_one(method: Method, buffers: Buffers, item: Item, held_out: bool, spp: int, flip: FlipConfig, trim: float,
               split: Split | None) -> tuple[np.ndarray, ItemResultRow]:
    out = np.asarray(method.fn(buffers))
    reference = item.reference
    if out.shape != reference.shape:
        raise ValueError(f"method {method.name!r} returned shape {out.shape}, expected {reference.shape}")
    s = score(finite(out), reference, flip, trim)
    row = ItemResultRow(method=method.name, item=item.index, scene=scene_of(item), held_out=held_out, spp=spp,
                        **{f.name: getattr(s, f.name) for f in fields(Scores)},
                        nonfinite=int(np.count_nonzero(~np.isfinite(out))))
    parts = split(buffers, reference) if split is not None else None
    if parts is not None:
        filtered = finite(parts.filtered_reference)
        row.bias_relmse = relative_squared_error(filtered - reference, reference, trim)
        row.variance_relmse = relative_squared_error(finite(parts.output) - filtered, reference, trim)
    return out, row


def evaluate(
    items: list[Item],
    methods: list[Method],
    spps: list[int] | None = None,
    strip_items: int = 1,
    flip: FlipConfig = FlipConfig(),
    trim: float = 0.0,
    splits: Mapping[str, Split] | None = None,
    held_out: list[Item] | None = None,
    identical: IdenticalOutputs | None = None,
) -> tuple[list[ItemResultRow], list[Strip]]:
    """Run every method once on every item (``items``: test items; ``held_out``: items of scenes
    never trained on) at every total spp in ``spps`` (default: each item's ``total_spps``) and
    score it against ``item.reference`` (metrics trimmed by ``trim``). Each method gets
    ``method_inputs``; ``splits``: method name -> bias/variance split, for kernel predictors;
    ``identical`` observes every input's outputs.

    Returns one row per (item, spp, method), in that order, and a ``Strip`` per spp for the first
    ``strip_items`` test and held-out items. Non-finite outputs are counted in the rows and
    scored with those values replaced by 0."""
    held_out = held_out or []
    _check(items + held_out, methods)
    splits = splits or {}
    rows: list[ItemResultRow] = []
    strips: list[Strip] = []
    for group, is_held_out in ((items, False), (held_out, True)):
        for n, item in enumerate(group):
            for spp in sorted(spps if spps is not None else item.total_spps):
                outputs, errors = {}, {}
                for method in methods:
                    out, row = _score_one(method, method_inputs(method, item, spp), item, is_held_out, spp, flip,
                                          trim, splits.get(method.name))
                    rows.append(row)
                    outputs[method.name], errors[method.name] = out, row.relmse
                if identical is not None:
                    identical.observe(outputs)
                if n < strip_items:
                    strips.append(Strip(item.index, scene_of(item), is_held_out, spp, outputs, errors,
                                        item.reference))
    return rows, strips


def interval(values: list[float]) -> tuple[float, float] | None:
    """Bootstrap ``CONFIDENCE`` interval of the mean of ``values`` (percentile method, seeded);
    None for fewer than two values, the value itself when they are all equal."""
    if len(values) < 2:
        return None
    if min(values) == max(values):
        return values[0], values[0]
    res = bootstrap((np.asarray(values),), np.mean, n_resamples=BOOTSTRAP_RESAMPLES, confidence_level=CONFIDENCE,
                    method="percentile", rng=np.random.default_rng(BOOTSTRAP_SEED))
    return float(res.confidence_interval.low), float(res.confidence_interval.high)


def _optional_mean(values: list[float | None]) -> float | None:
    return None if any(v is None for v in values) else float(np.mean(values))


def _row(method: str, scene: str, held_out: bool, spp: int, group: list[ItemResultRow], floor: float,
         seconds: float) -> ResultRow:
    rel = [r.relmse for r in group]
    means = {f: float(np.mean([getattr(r, f) for r in group])) for f in ("mse", "mape", "ssim", "psnr", "flip")}
    return ResultRow(method=method, scene=scene, held_out=held_out, spp=spp, relmse=float(np.mean(rel)),
                     relmse_min=min(rel), relmse_max=max(rel), relmse_ci90=interval(rel), noise_floor=floor, **means,
                     seconds_per_mpx=seconds, n_items=len(group), nonfinite_values=sum(r.nonfinite for r in group),
                     nonfinite_items=sum(r.nonfinite > 0 for r in group),
                     bias_relmse=_optional_mean([r.bias_relmse for r in group]),
                     variance_relmse=_optional_mean([r.variance_relmse for r in group]))


def aggregate(per_item: list[ItemResultRow], floors: Mapping[tuple[bool, str, int], float],
              seconds_per_mpx: Mapping[str, float]) -> list[ResultRow]:
    """Rows per (scene, spp, method): every test scene (first seen first), ``ALL_SCENES`` (every
    test scene's items pooled; only with two or more test scenes), then every held-out scene.
    ``floors``: (held out, scene, item index) -> the item's noise floor; ``seconds_per_mpx``: method ->
    its timing. ``within_noise`` marks the rows whose relMSE is within the mean floor of the best
    of their (scene, spp)."""
    groups: dict[tuple[str, bool, int, str], list[ItemResultRow]] = defaultdict(list)
    for r in per_item:
        groups[(r.scene, r.held_out, r.spp, r.method)].append(r)
    test_scenes = list(dict.fromkeys(r.scene for r in per_item if not r.held_out))
    if len(test_scenes) > 1:
        for r in per_item:
            if not r.held_out:
                groups[(ALL_SCENES, False, r.spp, r.method)].append(r)
        test_scenes.append(ALL_SCENES)
    scene_order = {(s, False): i for i, s in enumerate(test_scenes)}
    for r in per_item:
        if r.held_out:
            scene_order.setdefault((r.scene, True), len(scene_order))
    method_order = {m: i for i, m in enumerate(dict.fromkeys(r.method for r in per_item))}
    keys = sorted(groups, key=lambda k: (scene_order[(k[0], k[1])], k[2], method_order[k[3]]))
    rows = []
    for scene, held_out, spp, method in keys:
        group = groups[(scene, held_out, spp, method)]
        floor = float(np.mean([floors[(r.held_out, r.scene, r.item)] for r in group]))
        rows.append(_row(method, scene, held_out, spp, group, floor, seconds_per_mpx.get(method, 0.0)))
    best: dict[tuple[str, bool, int], float] = {}
    for r in rows:
        key = (r.scene, r.held_out, r.spp)
        best[key] = min(best.get(key, np.inf), r.relmse)
    for r in rows:
        r.within_noise = r.relmse - best[(r.scene, r.held_out, r.spp)] <= r.noise_floor
    return rows
