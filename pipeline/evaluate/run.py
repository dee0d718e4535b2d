"""Evaluate methods on held-out items: per-item metrics and timing, averaged per (method, scene, spp)."""
from __future__ import annotations

from collections import defaultdict
from collections.abc import Callable, Mapping
from dataclasses import dataclass, fields

import numpy as np

from pipeline.evaluate.methods import Buffers, Method, method_inputs
from pipeline.evaluate.metrics import Scores, relative_squared_error, score
from pipeline.evaluate.timing import Timer
from pipeline.store.item import Item
from schemas.report import ResultRow
from schemas.run import FlipConfig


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
    spp: int
    outputs: dict[str, np.ndarray]
    relmse: dict[str, float]
    reference: np.ndarray


@dataclass
class _Score:
    scores: Scores
    seconds_per_mpx: float
    nonfinite: int
    bias: float | None = None
    variance: float | None = None


def finite(img: np.ndarray) -> np.ndarray:
    """``img`` with NaN and +-inf replaced by 0 (a copy only where needed)."""
    img = np.asarray(img)
    return img if np.isfinite(img).all() else np.nan_to_num(img, nan=0.0, posinf=0.0, neginf=0.0)


def _score(method: Method, buffers: Buffers, reference: np.ndarray, timer: Timer, flip: FlipConfig, trim: float,
           split: Split | None) -> tuple[np.ndarray, _Score]:
    out, seconds = timer.run(method, buffers)
    out = np.asarray(out)
    if out.shape != reference.shape:
        raise ValueError(f"method {method.name!r} returned shape {out.shape}, expected {reference.shape}")
    result = _Score(score(finite(out), reference, flip, trim), seconds, int(np.count_nonzero(~np.isfinite(out))))
    parts = split(buffers, reference) if split is not None else None
    if parts is not None:
        filtered = finite(parts.filtered_reference)
        result.bias = relative_squared_error(filtered - reference, reference, trim)
        result.variance = relative_squared_error(finite(parts.output) - filtered, reference, trim)
    return out, result


def _check(items: list[Item], methods: list[Method]) -> None:
    names = [m.name for m in methods]
    if len(set(names)) != len(names):
        raise ValueError(f"method names must be unique, got {names}")
    for item in items:
        if item.split == "train":
            raise ValueError(f"item {item.index} is a training item; evaluate held-out items only")
        if item.reference is None:
            raise ValueError(f"item {item.index} has no reference")


def scene_of(item: Item) -> str:
    """``item.attrs['scene']``, 'unknown' if absent."""
    return str(item.attrs.get("scene", "unknown"))


def evaluate(
    items: list[Item],
    methods: list[Method],
    spps: list[int] | None = None,
    repeats: int = 3,
    strip_items: int = 1,
    flip: FlipConfig = FlipConfig(),
    timing_budget_s: float = 1.0,
    trim: float = 0.0,
    splits: Mapping[str, Split] | None = None,
) -> tuple[list[ResultRow], list[Strip]]:
    """Run every method on every held-out item at every total spp in ``spps`` (default: each
    item's ``total_spps``) and score it against ``item.reference`` (metrics trimmed by ``trim``).
    Each method gets ``method_inputs`` and is timed by one ``Timer(repeats, timing_budget_s)``.
    ``splits``: method name -> bias/variance split, for kernel predictors.

    Returns rows averaged over items per (method, scene, spp), ordered by scene (first seen), spp,
    then method order; and a ``Strip`` per spp for the first ``strip_items`` items. Non-finite
    outputs are counted in the rows and scored with those values replaced by 0."""
    _check(items, methods)
    splits = splits or {}
    timer = Timer(repeats, timing_budget_s)
    scores: dict[tuple[str, int, str], list[_Score]] = defaultdict(list)
    strips: list[Strip] = []
    for n, item in enumerate(items):
        scene = scene_of(item)
        reference = item.reference
        for spp in sorted(spps if spps is not None else item.total_spps):
            outputs, errors = {}, {}
            for method in methods:
                out, s = _score(method, method_inputs(method, item, spp), reference, timer, flip, trim,
                                splits.get(method.name))
                scores[(scene, spp, method.name)].append(s)
                outputs[method.name], errors[method.name] = out, s.scores.relmse
            if n < strip_items:
                strips.append(Strip(item.index, scene, spp, outputs, errors, reference))
    order = {m.name: i for i, m in enumerate(methods)}
    scene_order = {s: i for i, s in enumerate(dict.fromkeys(k[0] for k in scores))}
    keys = sorted(scores, key=lambda k: (scene_order[k[0]], k[1], order[k[2]]))
    return [_row(method, scene, spp, scores[(scene, spp, method)]) for scene, spp, method in keys], strips


def _optional_mean(values: list[float | None]) -> float | None:
    return None if any(v is None for v in values) else float(np.mean(values))


def _row(method: str, scene: str, spp: int, scores: list[_Score]) -> ResultRow:
    metrics = {f.name: float(np.mean([getattr(s.scores, f.name) for s in scores])) for f in fields(Scores)}
    return ResultRow(
        method=method,
        scene=scene,
        spp=spp,
        **metrics,
        seconds_per_mpx=float(np.mean([s.seconds_per_mpx for s in scores])),
        n_items=len(scores),
        nonfinite_values=sum(s.nonfinite for s in scores),
        nonfinite_items=sum(s.nonfinite > 0 for s in scores),
        bias_relmse=_optional_mean([s.bias for s in scores]),
        variance_relmse=_optional_mean([s.variance for s in scores]),
    )
