"""Stress cases for the stability suite, built from real rendered items.

Each corruption is deterministic given its seed and acts on both half buffers of one ladder rung
and the reference, so full buffers (``Item.buffers``) and halves stay consistent: a fault that
one sample would cause (a firefly, a NaN) lands in half A only, a property of the scene (an
emitter, a texture, darkness) in both halves and the reference. Buffers are (H, W, C) float32
linear HDR, as ``Item.half`` returns them.
"""
from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from pipeline.core import seeds
from pipeline.score.method import Buffers, Method, method_inputs
from pipeline.store.item import Item

#: (half A, half B, reference, samples per half, rng) -> the same, corrupted (inputs not modified).
Corruption = Callable[[Buffers, Buffers, np.ndarray, int, np.random.Generator], tuple[Buffers, Buffers, np.ndarray]]

FIREFLY_FRACTION = 0.002  # of the pixels
FIREFLY_GAIN = 1e3  # one sample's radiance, in units of the reference's mean
NONFINITE_FRACTION = 0.005  # of the pixels, for each of NaN colour, +inf colour and NaN normal
EMITTER_GAIN = 1e4  # the emitter's radiance, in units of the reference's mean
TEXTURE_LOW = 0.2  # the dark squares of the 1-pixel checker texture (the light ones are 1)


@dataclass(frozen=True)
class StressCase:
    """A method's input at total ``spp`` and its ``reference`` (H, W, 3): ``item`` (corrupted or
    re-rendered) at ``spp`` through ``method_inputs``, or, where ``item`` is None (the 1-spp case:
    a single half, so no half buffers for methods that need them), ``buffers`` as they are.
    ``held_out``: made from a held-out item (its methods' normal errors are the held-out items')."""

    name: str
    description: str
    spp: int
    reference: np.ndarray
    item: Item | None = None
    buffers: Buffers | None = None
    held_out: bool = False

    def inputs(self, method: Method) -> Buffers:
        return method_inputs(method, self.item, self.spp) if self.item is not None else dict(self.buffers)

    def noisy_color(self) -> np.ndarray:
        """The input's noisy colour (H, W, 3), what every method starts from."""
        return (self.item.buffers(self.spp) if self.item is not None else self.buffers)["color"]

    def unsupported(self, method: Method) -> str | None:
        """Why ``method`` cannot take this case's input (one line), or None when it can."""
        if method.halves and self.item is None:
            return "needs the two half buffers (A and B); this input is a single half"
        return None


def _pixels(rng: np.random.Generator, shape: tuple[int, int], fraction: float) -> tuple[np.ndarray, np.ndarray]:
    """Distinct random pixel coordinates, at least one."""
    h, w = shape
    flat = rng.choice(h * w, size=max(1, round(fraction * h * w)), replace=False)
    return np.unravel_index(flat, shape)


def fireflies(a: Buffers, b: Buffers, ref: np.ndarray, n: int, rng: np.random.Generator):
    """One sample of radiance ``FIREFLY_GAIN`` x mean(reference) at random pixels of half A: the
    mean rises by that / n and the variance of the mean by its square."""
    a = dict(a)
    ys, xs = _pixels(rng, ref.shape[:2], FIREFLY_FRACTION)
    jump = np.float32(FIREFLY_GAIN * max(float(ref.mean()), 1e-3) / n)
    a["color"], a["color_var"] = a["color"].copy(), a["color_var"].copy()
    a["color"][ys, xs] += jump
    a["color_var"][ys, xs] += jump**2
    return a, b, ref


def nonfinite(a: Buffers, b: Buffers, ref: np.ndarray, n: int, rng: np.random.Generator):
    """NaN colour (and variance) at random pixels of half A, +inf at others, NaN normals at others."""
    a = {k: v.copy() for k, v in a.items()}
    for name, value in (("color", np.nan), ("color", np.inf), ("normal", np.nan)):
        ys, xs = _pixels(rng, ref.shape[:2], NONFINITE_FRACTION)
        a[name][ys, xs] = value
        a[name + "_var"][ys, xs] = value
    return a, b, ref


def emitter(a: Buffers, b: Buffers, ref: np.ndarray, n: int, rng: np.random.Generator):
    """A visible emitter: a disc of radiance ``EMITTER_GAIN`` x mean(reference), noise-free, in
    both halves and the reference."""
    h, w = ref.shape[:2]
    radius = max(2, min(h, w) // 12)
    cy, cx = rng.integers(radius, h - radius), rng.integers(radius, w - radius)
    yy, xx = np.mgrid[0:h, 0:w]
    disc = (yy - cy) ** 2 + (xx - cx) ** 2 <= radius**2
    value = np.float32(EMITTER_GAIN * max(float(ref.mean()), 1e-3))

    def paint(buf: Buffers) -> Buffers:
        buf = dict(buf)
        buf["color"], buf["color_var"] = buf["color"].copy(), buf["color_var"].copy()
        buf["color"][disc], buf["color_var"][disc] = value, 0.0
        return buf

    ref = ref.copy()
    ref[disc] = value
    return paint(a), paint(b), ref


def black(a: Buffers, b: Buffers, ref: np.ndarray, n: int, rng: np.random.Generator):
    """Every light off: colour, its variance and the reference all 0; geometry buffers kept."""

    def dark(buf: Buffers) -> Buffers:
        return {**buf, "color": np.zeros_like(buf["color"]), "color_var": np.zeros_like(buf["color_var"])}

    return dark(a), dark(b), np.zeros_like(ref)


def checker_texture(a: Buffers, b: Buffers, ref: np.ndarray, n: int, rng: np.random.Generator):
    """A 1-pixel checker texture (``TEXTURE_LOW`` and 1, random phase) multiplying albedo, colour
    and the reference; variances scale by its square."""
    h, w = ref.shape[:2]
    yy, xx = np.mgrid[0:h, 0:w]
    t = np.where((yy + xx + rng.integers(2)) % 2 == 0, TEXTURE_LOW, 1.0).astype(np.float32)[..., None]

    def textured(buf: Buffers) -> Buffers:
        return {**buf, "color": buf["color"] * t, "color_var": buf["color_var"] * t * t,
                "albedo": buf["albedo"] * t, "albedo_var": buf["albedo_var"] * t * t}

    return textured(a), textured(b), ref * t


CORRUPTIONS: dict[str, tuple[Corruption, str]] = {
    "fireflies": (fireflies, f"{FIREFLY_FRACTION:.1%} of pixels with a {FIREFLY_GAIN:.0e} x mean sample"),
    "nonfinite": (nonfinite, f"NaN and +inf colour, NaN normals, {NONFINITE_FRACTION:.1%} of pixels each"),
    "extreme_hdr": (emitter, f"visible emitter disc at {EMITTER_GAIN:.0e} x the scene mean"),
    "black": (black, "all-black frame: colour and reference 0, geometry kept"),
    "high_frequency": (checker_texture, f"1-pixel checker texture ({TEXTURE_LOW} / 1) on albedo and colour"),
}


def nearest_spp(item: Item, spp: int) -> int:
    """The total spp of ``item`` closest to ``spp`` (the lower one on ties)."""
    return min(item.total_spps, key=lambda s: (abs(s - spp), s))


def _rung_item(item: Item, spp: int, a: Buffers, b: Buffers, ref: np.ndarray) -> Item:
    halves = {"A": {k: v[None] for k, v in a.items()}, "B": {k: v[None] for k, v in b.items()}}
    return Item(item.index, [spp // 2], halves, ref, dict(item.attrs))


def item_case(name: str, description: str, item: Item, spp: int, held_out: bool = False) -> StressCase:
    """``item`` as it is at total ``spp``."""
    return StressCase(name, description, spp, item.reference, item=item, held_out=held_out)


def stress_cases(item: Item, spp: int, seed: int) -> list[StressCase]:
    """The 1-spp case (half A at its lowest rung, alone) and every corruption of ``item`` at the
    total spp nearest ``spp``; corruption k draws from ``seeds.keyed(seed, k)``."""
    spp = nearest_spp(item, spp)
    low = item.ladder[0]
    cases = [StressCase(f"{low}spp", f"half buffer A alone at {low} spp (variance from both halves; no halves "
                                     "for methods that need them)", low, item.reference, buffers=item.half("A", low))]
    a, b = item.half("A", spp // 2), item.half("B", spp // 2)
    for k, (name, (corrupt, description)) in enumerate(CORRUPTIONS.items()):
        ca, cb, ref = corrupt(a, b, item.reference, spp // 2, seeds.keyed(seed, k))
        cases.append(item_case(name, f"{description}; {spp} spp", _rung_item(item, spp, ca, cb, ref), spp))
    return cases
