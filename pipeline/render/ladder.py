"""Rendering both half buffers over an spp ladder, and the reference, in few kernel launches.

One launch traces, for a tile of rows, 2 x (top rung) independent samples per pixel: the first
half go to buffer A, the second to B; a small path-traced reference can ride along in the same
launch (``reference_spp`` more samples per pixel, after the halves'). Every rung of both halves
comes from per-half running sums over the per-sample values (one more, small kernel), so the
whole ladder costs what one render of the same total spp costs. Per-sample values come straight
from the feature integrator (box filter semantics: a sample counts for the pixel it was taken
in). Rung s of a half is the mean of s samples and the
variance of that mean is (E[x^2] - E[x]^2) / (s - 1); at s = 1 a single half cannot estimate it,
so the halves' difference is used: var = (A - B)^2 / 2 (unbiased for one sample). The moments
are taken of x - x0 (x0: the half's first sample of that pixel), which leaves the variance
unchanged and avoids float32 cancellation. Means and variances are computed in float32 on the
device, straight into the packed half layout of ``pipeline.store.item``.
"""
from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np

from pipeline.store.item import FEATURE_CHANNELS, PACKED_WIDTH, buffer_slices, unpack_half

#: Most samples one kernel launch traces (bounds the wavefront's memory).
MAX_SAMPLES_PER_CALL = 1 << 22
N_CHANNELS = sum(FEATURE_CHANNELS.values())  # 11: colour RGB then the 8 feature channels


@dataclass
class LadderResult:
    """``packed[h]`` (L, H, W, ``PACKED_WIDTH``) float32 for h in 'A', 'B' (channel order of
    ``pipeline.store.item.packed_channels``); ``nonfinite`` counts the non-finite values that
    were found (and zeroed) per buffer name (and ``reference``); ``reference`` (H, W, 3) float32
    mean colour of the ``reference_spp`` extra samples per pixel, None without them; ``seconds``
    wall time."""

    packed: dict[str, np.ndarray]
    nonfinite: dict[str, int] = field(default_factory=dict)
    reference: np.ndarray | None = None
    seconds: float = 0.0

    @property
    def halves(self) -> dict[str, dict[str, np.ndarray]]:
        """``halves[h][name]`` (L, H, W, C): views into ``packed``."""
        return {h: unpack_half(p) for h, p in self.packed.items()}


def _tiles(height: int, width: int, spp: int) -> list[tuple[int, int]]:
    rows = max(1, MAX_SAMPLES_PER_CALL // max(1, width * spp))
    return [(y, min(height, y + rows)) for y in range(0, height, rows)]


def _trace(scene, y0: int, y1: int, spp: int, seed: int) -> list:
    """Trace ``spp`` samples for every pixel of rows [y0, y1): the 11 channel values (colour
    RGB weighted by the sensor, then the features) as lazy ``mi.Float`` arrays of
    (pixels x spp) entries, pixel-major (pixel p's samples are entries p*spp .. p*spp+spp-1)."""
    import drjit as dr
    import mitsuba as mi

    sensor = scene.sensors()[0]
    width, height = sensor.film().crop_size()
    n = (y1 - y0) * width * spp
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
    return [weight[0] * color[0], weight[1] * color[1], weight[2] * color[2]] + list(aovs)[: N_CHANNELS - 3]


def _slots(suffix: str) -> list[int]:
    """Packed channel of each of the 11 per-sample channels' mean (``suffix`` '') or
    variance ('_var')."""
    slices = buffer_slices()
    return [slices[name + suffix].start + c for name, k in FEATURE_CHANNELS.items() for c in range(k)]


def _rung_end(rung, ladder: list[int]):
    """spp of rung index ``rung`` (a ``mi.UInt32``) of ``ladder``, as a chain of selects
    (literals only: no host-to-device copy per launch); the top rung past the end."""
    import drjit as dr

    end = ladder[-1]
    for i in range(len(ladder) - 2, -1, -1):
        end = dr.select(rung == i, ladder[i], end)
    return end


def fits_one_launch(width: int, height: int, ladder: list[int], reference_spp: int) -> bool:
    """Whether both halves and a ``reference_spp`` reference fit one launch at width x height."""
    return width * height * (2 * ladder[-1] + reference_spp) <= MAX_SAMPLES_PER_CALL


def _packed_ladder(values: list, pixels: int, stride: int, top: int, ladder: list[int]) -> np.ndarray:
    """Means and variances of the mean of both halves at every rung, from per-sample
    ``values`` (11 arrays of pixels x ``stride`` entries: each pixel's first ``top`` samples
    are half A, the next ``top`` half B, any further ones are not read):
    (2, L, pixels, ``PACKED_WIDTH``) float32.

    One kernel: a thread per (pixel, half) walks the half's samples in order, accumulating
    the moments of x - x0, and writes the packed channels of each rung as it reaches it."""
    import drjit as dr
    import mitsuba as mi

    dr.eval(values)
    n_rungs = len(ladder)
    mean_slot, var_slot = _slots(""), _slots("_var")
    t = dr.arange(mi.UInt32, 2 * pixels)  # thread t: pixel t // 2, half t % 2
    p, half = t // 2, t % 2
    first = p * stride + half * top  # the half's first sample
    x0 = [dr.gather(mi.Float, v, first) for v in values]
    if ladder[0] == 1:  # one sample per half: the variance comes from the halves' difference
        other = [dr.gather(mi.Float, v, p * stride + (1 - half) * top) for v in values]
    out = dr.empty(mi.Float, 2 * n_rungs * pixels * PACKED_WIDTH)  # every entry is scattered once

    def body(k, rung, s1, s2):
        for c, v in enumerate(values):
            d = dr.gather(mi.Float, v, first + k) - x0[c]
            s1[c] += d
            s2[c] += d * d
        k += 1
        done = k == _rung_end(rung, ladder)
        n = mi.Float(k)
        at = ((half * n_rungs + rung) * pixels + p) * PACKED_WIDTH
        for c in range(len(values)):
            m = s1[c] / n
            var = dr.maximum(s2[c] / n - m * m, 0.0) / (n - 1.0)
            if ladder[0] == 1:
                var = dr.select(k == 1, 0.5 * dr.square(x0[c] - other[c]), var)
            dr.scatter(out, x0[c] + m, at + mean_slot[c], done)
            dr.scatter(out, var, at + var_slot[c], done)
        rung[done] += 1
        return k, rung, s1, s2

    zeros = [mi.Float(0.0) for _ in values]
    dr.while_loop((mi.UInt32(0), mi.UInt32(0), zeros, list(zeros)), lambda k, *_: k < top, body,
                  label="mcdp_ladder_moments")
    return out.numpy().reshape(2, n_rungs, pixels, PACKED_WIDTH)


def _reference_sums(color: list, pixels: int, stride: int, offset: int, spp: int) -> np.ndarray:
    """Per-pixel sums of ``spp`` colour samples starting at sample ``offset`` of each pixel's
    ``stride`` (``color``: 3 evaluated arrays of pixels x ``stride`` entries): (pixels, 3) float64."""
    import drjit as dr
    import mitsuba as mi

    i = dr.arange(mi.UInt32, pixels * spp)
    at = (i // spp) * stride + offset + i % spp
    sums = [dr.block_reduce(dr.ReduceOp.Add, dr.gather(mi.Float, v, at), spp, mode="evaluated") for v in color]
    return np.stack([s.numpy() for s in sums], axis=-1).astype(np.float64)


def _zero_nonfinite(packed: np.ndarray, counts: dict[str, int]) -> None:
    """Zero NaN/Inf entries of ``packed`` (..., ``PACKED_WIDTH``) in place, adding how many
    each buffer had to ``counts``."""
    if np.isfinite(packed).all():
        return
    bad = ~np.isfinite(packed)
    for name, s in buffer_slices().items():
        k = int(bad[..., s].sum())
        if k:
            counts[name] = counts.get(name, 0) + k
    packed[bad] = 0.0


def render_ladder(scene, ladder: list[int], seed: int, reference_spp: int = 0) -> LadderResult:
    """Halves A and B at every rung of ``ladder`` (per-half spp, increasing), from
    2 x ladder[-1] independent samples per pixel seeded by ``seed``; with ``reference_spp`` > 0
    also a path-traced reference from that many more samples per pixel of the same launches
    (independent of the halves': other sampler lanes), in ``LadderResult.reference``. A launch
    holds at least one row of width x (2 x top + ``reference_spp``) samples: keep that small
    (``fits_one_launch``); large references go through ``render_reference``."""
    t0 = time.perf_counter()
    width, height = scene.sensors()[0].film().crop_size()
    top = ladder[-1]
    stride = 2 * top + reference_spp
    tiles = _tiles(height, width, stride)
    parts, ref_parts = [], []
    for tile, (y0, y1) in enumerate(tiles):
        pixels = (y1 - y0) * width
        values = _trace(scene, y0, y1, stride, seed + 7919 * tile)
        parts.append(_packed_ladder(values, pixels, stride, top, ladder))
        if reference_spp:
            ref_parts.append(_reference_sums(values[:3], pixels, stride, 2 * top, reference_spp))
    full = parts[0] if len(parts) == 1 else np.concatenate(parts, axis=2)
    full = full.reshape(2, len(ladder), height, width, PACKED_WIDTH)
    nonfinite: dict[str, int] = {}
    _zero_nonfinite(full, nonfinite)
    reference = None
    if reference_spp:
        reference = (np.concatenate(ref_parts).reshape(height, width, 3) / reference_spp).astype(np.float32)
        bad = ~np.isfinite(reference)
        if bad.any():
            nonfinite["reference"] = int(bad.sum())
            reference[bad] = 0.0
    return LadderResult(packed={"A": full[0], "B": full[1]}, nonfinite=nonfinite, reference=reference,
                        seconds=time.perf_counter() - t0)


def render_reference(scene, spp: int, seed: int) -> tuple[np.ndarray, int, float]:
    """Path-traced reference colour (H, W, 3) float32 at ``spp`` samples per pixel, its
    non-finite count (zeroed) and wall seconds. ``seed`` must differ from the ladder's."""
    import drjit as dr

    t0 = time.perf_counter()
    width, height = scene.sensors()[0].film().crop_size()
    ref = np.zeros((height, width, 3))
    per_call = max(1, MAX_SAMPLES_PER_CALL // (width * height))
    done, call = 0, 0
    while done < spp:  # a huge spp is split into several launches of the whole image
        k = min(per_call, spp - done)
        for tile, (y0, y1) in enumerate(_tiles(height, width, k)):
            color = _trace(scene, y0, y1, k, seed + 7919 * (tile + 1000 * call))[:3]
            dr.eval(color)  # one launch for all three channels
            sums = [dr.block_reduce(dr.ReduceOp.Add, v, k, mode="evaluated") for v in color]
            ref[y0:y1] += np.stack([s.numpy() for s in sums], axis=-1).reshape(y1 - y0, width, 3)
        done += k
        call += 1
    out = (ref / spp).astype(np.float32)
    bad = ~np.isfinite(out)
    out[bad] = 0.0
    return out, int(bad.sum()), time.perf_counter() - t0
