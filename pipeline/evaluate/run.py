"""Evaluate methods on held-out items: per-item metrics and timing, averaged per (method, scene, spp)."""
from __future__ import annotations

from collections import defaultdict
from dataclasses import dataclass

import numpy as np

from pipeline.evaluate.methods import Method, time_method
from pipeline.evaluate.metrics import mape, psnr, relmse, ssim
from pipeline.store.item import Item
from schemas.report import ResultRow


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
    relmse: float
    mape: float
    ssim: float
    psnr: float
    seconds_per_mpx: float
    nonfinite: int


def _score(
    method: Method, buffers: dict[str, np.ndarray], reference: np.ndarray, repeats: int
) -> tuple[np.ndarray, _Score]:
    out, seconds = time_method(method, buffers, repeats)
    out = np.asarray(out)
    if out.shape != reference.shape:
        raise ValueError(f"method {method.name!r} returned shape {out.shape}, expected {reference.shape}")
    nonfinite = int(np.count_nonzero(~np.isfinite(out)))
    x = np.nan_to_num(out, nan=0.0, posinf=0.0, neginf=0.0)
    metrics = (relmse(x, reference), mape(x, reference), ssim(x, reference), psnr(x, reference))
    return out, _Score(*metrics, seconds_per_mpx=seconds, nonfinite=nonfinite)


def _check(items: list[Item], methods: list[Method]) -> None:
    names = [m.name for m in methods]
    if len(set(names)) != len(names):
        raise ValueError(f"method names must be unique, got {names}")
    for item in items:
        if item.split == "train":
            raise ValueError(f"item {item.index} is a training item; evaluate held-out items only")
        if item.reference is None:
            raise ValueError(f"item {item.index} has no reference")


def evaluate(
    items: list[Item],
    methods: list[Method],
    spps: list[int] | None = None,
    repeats: int = 3,
    strip_items: int = 1,
) -> tuple[list[ResultRow], list[Strip]]:
    """Run every method on every held-out item at every total spp in ``spps`` (default: each
    item's ``total_spps``) and score it against ``item.reference``.

    Returns rows averaged over items per (method, scene, spp), ordered by scene (first seen), spp,
    then method order; and a ``Strip`` per spp for the first ``strip_items`` items. Scene is
    ``item.attrs['scene']`` ("unknown" if absent). Non-finite outputs are counted in the rows
    and scored with those values replaced by 0."""
    _check(items, methods)
    scores: dict[tuple[str, int, str], list[_Score]] = defaultdict(list)
    strips: list[Strip] = []
    for n, item in enumerate(items):
        scene = str(item.attrs.get("scene", "unknown"))
        reference = item.reference
        for spp in sorted(spps if spps is not None else item.total_spps):
            buffers = item.buffers(spp)
            outputs, errors = {}, {}
            for method in methods:
                out, score = _score(method, buffers, reference, repeats)
                scores[(scene, spp, method.name)].append(score)
                outputs[method.name], errors[method.name] = out, score.relmse
            if n < strip_items:
                strips.append(Strip(item.index, scene, spp, outputs, errors, reference))
    order = {m.name: i for i, m in enumerate(methods)}
    scene_order = {s: i for i, s in enumerate(dict.fromkeys(k[0] for k in scores))}
    keys = sorted(scores, key=lambda k: (scene_order[k[0]], k[1], order[k[2]]))
    return [_row(method, scene, spp, scores[(scene, spp, method)]) for scene, spp, method in keys], strips


def _row(method: str, scene: str, spp: int, scores: list[_Score]) -> ResultRow:
    def mean(field: str) -> float:
        return float(np.mean([getattr(s, field) for s in scores]))

    return ResultRow(
        method=method,
        scene=scene,
        spp=spp,
        relmse=mean("relmse"),
        mape=mean("mape"),
        ssim=mean("ssim"),
        psnr=mean("psnr"),
        seconds_per_mpx=mean("seconds_per_mpx"),
        n_items=len(scores),
        nonfinite_values=sum(s.nonfinite for s in scores),
        nonfinite_items=sum(s.nonfinite > 0 for s in scores),
    )
