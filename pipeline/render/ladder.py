"""Progressive rendering of both half buffers over an spp ladder, and the reference.

Each pass is one seeded ``mi.render`` of the feature integrator; with a box pixel filter its
output is the per-pixel mean of the pass's samples (first and second moments), so passes merge
exactly into every rung of the ladder. Rung s of half A is the mean of s samples; the variance
of that mean is (E[x^2] - E[x]^2) / (s - 1). At s = 1 a single half cannot estimate it, so the
two halves' difference is used: var = (A - B)^2 / 2 (unbiased for one sample).
"""
from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np

from pipeline.render.channels import AOV_CHANNELS, CHANNELS
from pipeline.store.item import FEATURE_CHANNELS

#: Most samples one ``mi.render`` call traces (bounds the wavefront's memory).
MAX_SAMPLES_PER_CALL = 1 << 22


@dataclass
class LadderResult:
    """``halves[h][name]`` (L, H, W, C) float32 for h in 'A', 'B'; ``nonfinite`` counts the
    non-finite values that were found (and zeroed) per buffer name; ``seconds`` wall time."""

    halves: dict[str, dict[str, np.ndarray]]
    nonfinite: dict[str, int] = field(default_factory=dict)
    seconds: float = 0.0


def _render_moments(scene, spp: int, seed: int) -> tuple[np.ndarray, np.ndarray, int]:
    """Sum over samples of x and x^2 for the 11 feature channels, (H, W, 11) float64 each,
    from ``spp`` samples with one seed (split into several calls when large)."""
    import mitsuba as mi

    res = scene.sensors()[0].film().crop_size()
    per_call = max(1, MAX_SAMPLES_PER_CALL // int(res[0] * res[1]))
    s1 = s2 = None
    done, call = 0, 0
    while done < spp:
        n = min(per_call, spp - done)
        out = np.asarray(mi.render(scene, spp=n, seed=seed + call * 0x9E3779B), dtype=np.float64)
        m1 = np.concatenate([out[..., :3], out[..., 3:3 + len(CHANNELS) - 3]], axis=-1)
        m2 = out[..., 3 + len(CHANNELS) - 3: 3 + len(AOV_CHANNELS)]
        s1 = m1 * n if s1 is None else s1 + m1 * n
        s2 = m2 * n if s2 is None else s2 + m2 * n
        done += n
        call += 1
    return s1, s2, spp


def _split(arr: np.ndarray) -> dict[str, np.ndarray]:
    """(..., 11) channel array -> feature dict."""
    out, c = {}, 0
    for name, n in FEATURE_CHANNELS.items():
        out[name] = arr[..., c:c + n]
        c += n
    return out


def render_ladder(scene, ladder: list[int], seeds_a: list[int], seeds_b: list[int]) -> LadderResult:
    """Render halves A and B at every rung of ``ladder`` (per-half spp), one pass per rung
    increment, each pass with its own seed (``len(seeds_*) == len(ladder)``)."""
    t0 = time.perf_counter()
    means: dict[str, list[np.ndarray]] = {"A": [], "B": []}
    vars_: dict[str, list[np.ndarray]] = {"A": [], "B": []}
    for half, seeds in (("A", seeds_a), ("B", seeds_b)):
        s1 = s2 = None
        prev = 0
        for rung, seed in zip(ladder, seeds):
            p1, p2, _ = _render_moments(scene, rung - prev, seed)
            s1 = p1 if s1 is None else s1 + p1
            s2 = p2 if s2 is None else s2 + p2
            prev = rung
            mean = s1 / rung
            var = np.maximum(s2 / rung - mean * mean, 0.0) / (rung - 1) if rung > 1 else None
            means[half].append(mean)
            vars_[half].append(var)
    for rung_i, rung in enumerate(ladder):
        if rung == 1:
            cross = 0.5 * (means["A"][rung_i] - means["B"][rung_i]) ** 2
            vars_["A"][rung_i] = vars_["B"][rung_i] = cross
    halves: dict[str, dict[str, np.ndarray]] = {}
    nonfinite: dict[str, int] = {}
    for half in ("A", "B"):
        m = _split(np.stack(means[half]).astype(np.float32))
        v = _split(np.stack(vars_[half]).astype(np.float32))
        bufs = {}
        for name in FEATURE_CHANNELS:
            for key, arr in ((name, m[name]), (name + "_var", v[name])):
                bad = ~np.isfinite(arr)
                if bad.any():
                    nonfinite[key] = nonfinite.get(key, 0) + int(bad.sum())
                    arr = np.where(bad, 0.0, arr).astype(np.float32)
                bufs[key] = np.ascontiguousarray(arr)
        halves[half] = bufs
    return LadderResult(halves=halves, nonfinite=nonfinite, seconds=time.perf_counter() - t0)


def render_reference(scene, spp: int, seeds: list[int]) -> tuple[np.ndarray, int, float]:
    """Path-traced reference colour (H, W, 3) float32 at ``spp`` samples, its non-finite count
    (zeroed) and wall seconds. ``seeds`` must be independent of the ladder's seeds."""
    t0 = time.perf_counter()
    s1, _, _ = _render_moments(scene, spp, seeds[0])
    ref = (s1[..., :3] / spp).astype(np.float32)
    bad = ~np.isfinite(ref)
    return np.where(bad, 0.0, ref).astype(np.float32), int(bad.sum()), time.perf_counter() - t0
