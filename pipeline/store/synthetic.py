"""Synthetic ``Item``s with known noise statistics, for tests and smoke runs without a renderer.

The scene is a few axis-aligned rectangles (each with its own albedo, normal and depth) over a
background, lit by a smooth HDR field plus a direct light behind a soft shadow. Every sample
jitters its position inside the pixel (edges are anti-aliased, so features are noisy there), draws
the shadow ray as Bernoulli(p) and multiplies the lighting by Exponential(1) noise. Buffers are
sample means with the variance of the mean ((m2 - m1^2) / n), as the renderer stores them; the
reference is the expectation, estimated noise-free on a 16 x 16 sub-pixel grid.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from pipeline.store.item import FEATURE_CHANNELS, Item


@dataclass(frozen=True)
class _Scene:
    rects: np.ndarray  # (R, 4) y0, x0, y1, x1 in pixels
    albedo: np.ndarray  # (R + 1, 3), row 0 the background
    normal: np.ndarray  # (R + 1, 3)
    depth: np.ndarray  # (R + 1,)
    light: np.ndarray  # (3,) centre y, x (pixels) and radius of the bright spot
    shadow: np.ndarray  # (3,) centre y, x and radius of the shadow disc


def _random_scene(rng: np.random.Generator, height: int, width: int, rects: int) -> _Scene:
    y0 = rng.uniform(0, 0.7 * height, rects)
    x0 = rng.uniform(0, 0.7 * width, rects)
    ys = rng.uniform(0.15 * height, 0.5 * height, rects)
    xs = rng.uniform(0.15 * width, 0.5 * width, rects)
    normal = rng.normal(size=(rects + 1, 3))
    normal /= np.linalg.norm(normal, axis=1, keepdims=True)
    size = min(height, width)
    return _Scene(
        rects=np.stack([y0, x0, y0 + ys, x0 + xs], axis=1),
        albedo=rng.uniform(0.05, 0.9, (rects + 1, 3)),
        normal=normal,
        depth=rng.uniform(1.0, 6.0, rects + 1),
        light=np.array([rng.uniform(0, height), rng.uniform(0, width), rng.uniform(0.2, 0.5) * size]),
        shadow=np.array([rng.uniform(0, height), rng.uniform(0, width), rng.uniform(0.15, 0.35) * size]),
    )


def _region(scene: _Scene, y: np.ndarray, x: np.ndarray) -> np.ndarray:
    """Region id at continuous positions: the last rectangle containing the point, 0 if none."""
    rid = np.zeros(y.shape, dtype=np.int64)
    for r, (y0, x0, y1, x1) in enumerate(scene.rects, start=1):
        rid[(y >= y0) & (y < y1) & (x >= x0) & (x < x1)] = r
    return rid


def _shade(scene: _Scene, y: np.ndarray, x: np.ndarray) -> tuple[np.ndarray, ...]:
    """Per-position albedo (..., 3), normal (..., 3), depth (...), ambient and direct irradiance
    (...) and the probability (...) that the shadow ray is unoccluded."""
    rid = _region(scene, y, x)
    ly, lx, lr = scene.light
    sy, sx, sr = scene.shadow
    ambient = 0.3 + 0.2 * np.sin(0.07 * y + 0.05 * x) ** 2
    direct = 4.0 * np.exp(-((y - ly) ** 2 + (x - lx) ** 2) / (2 * lr**2))
    unoccluded = np.clip((np.hypot(y - sy, x - sx) - sr) / (0.3 * sr) + 0.5, 0.0, 1.0)
    depth = scene.depth[rid] + 0.01 * (y + x)
    return scene.albedo[rid], scene.normal[rid], depth, ambient, direct, unoccluded


def _samples(scene: _Scene, rng: np.random.Generator, height: int, width: int, n: int) -> dict[str, np.ndarray]:
    """``n`` jittered samples per pixel: name -> (n, H, W, C) float64."""
    y = np.arange(height)[None, :, None] + rng.random((n, height, width))
    x = np.arange(width)[None, None, :] + rng.random((n, height, width))
    albedo, normal, depth, ambient, direct, p = _shade(scene, y, x)
    visible = (rng.random(p.shape) < p).astype(np.float64)
    light = ambient * rng.exponential(size=p.shape) + direct * visible * rng.exponential(size=p.shape)
    return {
        "color": albedo * light[..., None],
        "albedo": albedo,
        "normal": normal,
        "depth": depth[..., None],
        "visibility": visible[..., None],
    }


def _reference(scene: _Scene, height: int, width: int, grid: int = 16) -> np.ndarray:
    offsets = (np.arange(grid) + 0.5) / grid
    oy, ox = np.meshgrid(offsets, offsets, indexing="ij")
    y = np.arange(height)[:, None, None] + oy.reshape(-1)[None, None, :]
    x = np.arange(width)[None, :, None] + ox.reshape(-1)[None, None, :]
    albedo, _, _, ambient, direct, p = _shade(scene, np.broadcast_to(y, (height, width, grid * grid)),
                                              np.broadcast_to(x, (height, width, grid * grid)))
    return (albedo * (ambient + direct * p)[..., None]).mean(axis=2).astype(np.float32)


def _half(samples: dict[str, np.ndarray], ladder: list[int]) -> dict[str, np.ndarray]:
    """Progressive half buffer: rung l is the mean of the first ladder[l] samples."""
    out: dict[str, list[np.ndarray]] = {}
    for name in FEATURE_CHANNELS:
        for spp in ladder:
            s = samples[name][:spp]
            mean = s.mean(axis=0)
            var = np.maximum((s * s).mean(axis=0) - mean * mean, 0.0) / spp
            out.setdefault(name, []).append(mean.astype(np.float32))
            out.setdefault(name + "_var", []).append(var.astype(np.float32))
    return {k: np.stack(v) for k, v in out.items()}


def synthetic_item(index: int, *, height: int = 32, width: int = 32, ladder: list[int] | None = None,
                   split: str = "train", seed: int = 0, rects: int = 3, scene: str = "synthetic") -> Item:
    """One synthetic item of ``split`` ('train', 'validation' or 'test') and ``scene`` (recorded in
    its attrs, as the renderer does); halves are (L, H, W, C) float32, the reference (H, W, 3)
    float32. Deterministic in (seed, index)."""
    ladder = ladder or [1, 2, 4]
    rng = np.random.default_rng([seed, index])
    content = _random_scene(rng, height, width, rects)
    halves = {h: _half(_samples(content, rng, height, width, ladder[-1]), ladder) for h in ("A", "B")}
    return Item(index=index, ladder=list(ladder), halves=halves, reference=_reference(content, height, width),
                attrs={"split": split, "scene": scene, "synthetic": True})
