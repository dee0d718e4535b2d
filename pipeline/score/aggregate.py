"""Reductions of ``pipeline.score.loop.ItemScore`` rows: plain means by any grouping (validation,
sweep, studies) and the evaluation's per (method, scene, spp) rows with the spread over items,
the bootstrap interval, the reference noise floor, the floor-corrected relMSE, the timing and
the per-cell judgements of ``pipeline.score.compare``."""
from __future__ import annotations

from collections import defaultdict
from collections.abc import Callable, Hashable, Mapping, Sequence

import numpy as np
from scipy.stats import bootstrap

from pipeline.score.compare import mark_cells
from pipeline.score.loop import ItemScore
from schemas.report import ALL_SCENES, ItemResultRow, MethodTiming, ResultRow

#: Bootstrap of the mean relMSE over items: resamples, confidence level, seed.
BOOTSTRAP_RESAMPLES, CONFIDENCE, BOOTSTRAP_SEED = 2000, 0.9, 0
#: The metrics a ``ResultRow`` averages besides relMSE.
AVERAGED = ("mse", "mape", "ssim", "psnr", "flip")


def mean(rows: Sequence[ItemScore], metric: str) -> float:
    """Mean of ``metric`` over ``rows``."""
    return float(np.mean([r.values[metric] for r in rows]))


def means(rows: Sequence[ItemScore], metric: str, key: Callable[[ItemScore], Hashable],
          pool: Hashable | None = None) -> dict:
    """Group key -> mean of ``metric`` over the rows of that group (``key`` of a row), groups in
    first-seen order; with ``pool``, also ``pool`` -> the mean over every row when there are two
    or more groups."""
    groups: dict = defaultdict(list)
    for r in rows:
        groups[key(r)].append(r.values[metric])
    if pool is not None and len(groups) > 1:
        groups[pool] = [r.values[metric] for r in rows]
    return {k: float(np.mean(v)) for k, v in groups.items()}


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


def _row(key: tuple[str, bool, int, str], group: list[ItemResultRow], floor: float, timing: MethodTiming | None
         ) -> ResultRow:
    scene, held_out, spp, method = key
    rel = [r.relmse for r in group]
    return ResultRow(method=method, scene=scene, held_out=held_out, spp=spp, relmse=float(np.mean(rel)),
                     relmse_min=min(rel), relmse_max=max(rel), relmse_ci90=interval(rel), noise_floor=floor,
                     relmse_corrected=_optional_mean([r.relmse_corrected for r in group]),
                     **{f: float(np.mean([getattr(r, f) for r in group])) for f in AVERAGED},
                     seconds_per_mpx=timing.median if timing else 0.0,
                     seconds_iqr=(timing.q1, timing.q3) if timing and timing.runs else None, n_items=len(group),
                     nonfinite_values=sum(r.nonfinite for r in group),
                     nonfinite_items=sum(r.nonfinite > 0 for r in group),
                     bias_relmse=_optional_mean([r.bias_relmse for r in group]),
                     variance_relmse=_optional_mean([r.variance_relmse for r in group]))


def _groups(per_item: list[ItemResultRow]) -> dict[tuple[str, bool, int, str], list[ItemResultRow]]:
    """(scene, held out, spp, method) -> rows, in report order: every test scene (first seen
    first), ``ALL_SCENES`` (pooled; only with two or more test scenes), then every held-out scene."""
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
    return {k: groups[k] for k in keys}


def aggregate(per_item: list[ItemResultRow], floors: Mapping[tuple[bool, str, int], float],
              timings: Mapping[str, MethodTiming], noisy: str | None = None, references: Sequence[str] = ()
              ) -> list[ResultRow]:
    """Rows per (scene, spp, method) in ``_groups`` order. ``floors``: (held out, scene, item
    index) -> the item's noise floor; ``timings``: method -> its timing; ``noisy``: the input's
    method name and ``references``: the stock OIDN modes, for ``compare.mark_cells``."""
    groups = _groups(per_item)
    rows = [_row(key, group, float(np.mean([floors[(r.held_out, r.scene, r.item)] for r in group])),
                 timings.get(key[3])) for key, group in groups.items()]
    mark_cells(rows, groups, noisy, references)
    return rows
