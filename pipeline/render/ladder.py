"""Rendering both half buffers over an spp ladder, and the reference, in few kernel launches.

One launch traces, for a tile of rows, 2 x (top rung) independent samples per pixel: the first
half go to buffer A, the second to B. Every rung of both halves comes from prefix sums over the
per-sample values, so the whole ladder costs what one render of the same total spp costs.
Per-sample values come straight from the feature integrator (box filter semantics: a sample
counts for the pixel it was taken in). Rung s of a half is the mean of s samples and the
variance of that mean is (E[x^2] - E[x]^2) / (s - 1); at s = 1 a single half cannot estimate it,
so the halves' difference is used: var = (A - B)^2 / 2 (unbiased for one sample).
"""
from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np

from pipeline.store.item import FEATURE_CHANNELS

#: Most samples one kernel launch traces (bounds the wavefront's memory).
MAX_SAMPLES_PER_CALL = 1 << 22
N_CHANNELS = sum(FEATURE_CHANNELS.values())  # 11: colour RGB then the 8 feature channels


@dataclass
class LadderResult:
    """``halves[h][name]`` (L, H, W, C) float32 for h in 'A', 'B'; ``nonfinite`` counts the
    non-finite values that were found (and zeroed) per buffer name; ``seconds`` wall time."""

    halves: dict[str, dict[str, np.ndarray]]
    nonfinite: dict[str, int] = field(default_factory=dict)
    seconds: float = 0.0


def _tiles(height: int, width: int, spp: int) -> list[tuple[int, int]]:
    rows = max(1, MAX_SAMPLES_PER_CALL // max(1, width * spp))
    return [(y, min(height, y + rows)) for y in range(0, height, rows)]


def _trace(scene, y0: int, y1: int, spp: int, seed: int, ends: list[int]) -> np.ndarray:
    """Trace ``spp`` samples for every pixel of rows [y0, y1) and return, per pixel, the sums of
    the 11 channel values and of their squares over each pixel's first ``e`` samples for every
    ``e`` in ``ends``: (pixels, len(ends), 2, 11) float64 (axis 2: value, square)."""
    import drjit as dr
    import mitsuba as mi

    sensor = scene.sensors()[0]
    width, height = sensor.film().crop_size()
    pixels = (y1 - y0) * width
    n = pixels * spp
    sampler = sensor.sampler().clone()
    sampler.set_sample_count(spp)
    sampler.set_samples_per_wavefront(spp)
    sampler.seed(seed, n)
    pixel = dr.arange(mi.UInt32, n) // dr.opaque(mi.UInt32, spp)
    py = pixel // width
    px = pixel - py * width
    pos = (mi.Vector2f(mi.Float(px), mi.Float(py + y0)) + sampler.next_2d()) * \
        mi.ScalarVector2f(1.0 / width, 1.0 / height)
    ray, weight = sensor.sample_ray(sensor.shutter_open(), 0.0, pos, mi.Vector2f(0.5))
    color, _, aovs = scene.integrator().sample(scene, sampler, ray, None, mi.Bool(True))
    values = [weight[0] * color[0], weight[1] * color[1], weight[2] * color[2]] + list(aovs)[: N_CHANNELS - 3]
    dr.eval(values)
    # inclusive per-pixel prefix sums, read at each end: all on the device, no per-sample copy
    at = dr.arange(mi.UInt32, pixels * len(ends))
    at = (at // len(ends)) * spp + dr.gather(mi.UInt32, mi.UInt32(ends), at % len(ends)) - 1
    out = []
    for v in values:
        for w in (v, v * v):
            out.append(dr.gather(mi.Float, dr.block_prefix_sum(w, spp, exclusive=False), at))
    dr.eval(out)
    return np.stack([np.asarray(o, dtype=np.float64) for o in out], axis=-1).reshape(pixels, len(ends), N_CHANNELS, 2) \
        .transpose(0, 1, 3, 2)


def _split(arr: np.ndarray) -> dict[str, np.ndarray]:
    """(..., 11) channel array -> feature dict."""
    out, c = {}, 0
    for name, n in FEATURE_CHANNELS.items():
        out[name] = arr[..., c:c + n]
        c += n
    return out


def _sanitize(name: str, arr: np.ndarray, counts: dict[str, int]) -> np.ndarray:
    bad = ~np.isfinite(arr)
    if bad.any():
        counts[name] = counts.get(name, 0) + int(bad.sum())
        arr = np.where(bad, 0.0, arr)
    return np.ascontiguousarray(arr, dtype=np.float32)


def render_ladder(scene, ladder: list[int], seed: int) -> LadderResult:
    """Halves A and B at every rung of ``ladder`` (per-half spp, increasing), from
    2 x ladder[-1] independent samples per pixel seeded by ``seed``."""
    t0 = time.perf_counter()
    width, height = scene.sensors()[0].film().crop_size()
    top = ladder[-1]
    ends = list(ladder) + [top + s for s in ladder]  # A's rungs, then B's (after A's samples)
    sums = np.zeros((height * width, len(ends), 2, N_CHANNELS))
    for tile, (y0, y1) in enumerate(_tiles(height, width, 2 * top)):
        x = _trace(scene, y0, y1, 2 * top, seed + 7919 * tile, ends)
        x[:, len(ladder):] -= x[:, len(ladder) - 1: len(ladder)]  # B: subtract A's samples
        sums[y0 * width: y1 * width] = x
    sums = sums.reshape(height, width, 2, len(ladder), 2, N_CHANNELS).transpose(2, 3, 0, 1, 4, 5)
    s1, s2 = sums[..., 0, :], sums[..., 1, :]  # (half, L, H, W, C)
    n = np.asarray(ladder, dtype=np.float64)[None, :, None, None, None]
    mean = s1 / n
    with np.errstate(divide="ignore", invalid="ignore"):
        var = np.maximum(s2 / n - mean * mean, 0.0) / (n - 1)
    if ladder[0] == 1:
        var[:, 0] = 0.5 * (mean[0, 0] - mean[1, 0]) ** 2
    nonfinite: dict[str, int] = {}
    halves = {}
    for h, half in enumerate("AB"):
        m, v = _split(mean[h]), _split(var[h])
        halves[half] = {}
        for name in FEATURE_CHANNELS:
            halves[half][name] = _sanitize(name, m[name], nonfinite)
            halves[half][name + "_var"] = _sanitize(name + "_var", v[name], nonfinite)
    return LadderResult(halves=halves, nonfinite=nonfinite, seconds=time.perf_counter() - t0)


def render_reference(scene, spp: int, seed: int) -> tuple[np.ndarray, int, float]:
    """Path-traced reference colour (H, W, 3) float32 at ``spp`` samples per pixel, its
    non-finite count (zeroed) and wall seconds. ``seed`` must differ from the ladder's."""
    t0 = time.perf_counter()
    width, height = scene.sensors()[0].film().crop_size()
    ref = np.zeros((height, width, 3))
    per_call = max(1, MAX_SAMPLES_PER_CALL // (width * height))
    done, call = 0, 0
    while done < spp:  # a huge spp is split into several launches of the whole image
        k = min(per_call, spp - done)
        for tile, (y0, y1) in enumerate(_tiles(height, width, k)):
            x = _trace(scene, y0, y1, k, seed + 7919 * (tile + 1000 * call), [k])
            ref[y0:y1] += x[:, 0, 0, :3].reshape(y1 - y0, width, 3)
        done += k
        call += 1
    counts: dict[str, int] = {}
    out = _sanitize("reference", ref / spp, counts)
    return out, counts.get("reference", 0), time.perf_counter() - t0
