"""Seeded procedural textures (numpy only): tileable wood, parquet, tiles and fabric, and a
clear-sky environment map. Every function is a pure function of its arguments.

A material texture is a ``Pattern``: ``albedo`` (S, S, 3) and ``roughness`` (S, S, 1) linear,
periodic over one tile of ``tile_m`` (u, v) metres, sampled at ``TEXTURE_SIZE`` pixels a side."""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

TEXTURE_SIZE = 256
#: Height of procedural environment maps (width is twice that).
SKY_HEIGHT = 128
#: Angular radius of the sun disk drawn into sky maps (degrees; larger than the real 0.27 so
#: that the map resolves it).
SUN_RADIUS_DEG = 2.0


@dataclass(frozen=True, eq=False)
class Pattern:
    albedo: np.ndarray
    roughness: np.ndarray
    tile_m: tuple[float, float]


def periodic_noise(rng: np.random.Generator, size: int, cycles: tuple[float, float]) -> np.ndarray:
    """(size, size) smooth noise, periodic over the image, zero mean, unit peak: white noise
    low-passed with a Gaussian whose width is ``cycles`` (x, y) per image."""
    spectrum = np.fft.fft2(rng.standard_normal((size, size)))
    fy, fx = np.meshgrid(np.fft.fftfreq(size) * size, np.fft.fftfreq(size) * size, indexing="ij")
    spectrum *= np.exp(-0.5 * ((fx / cycles[0]) ** 2 + (fy / cycles[1]) ** 2))
    out = np.real(np.fft.ifft2(spectrum))
    out -= out.mean()
    return out / max(float(np.abs(out).max()), 1e-12)


def _grid(size: int) -> tuple[np.ndarray, np.ndarray]:
    """Pixel-centre coordinates (x, y) in [0, 1) over the tile, each (size, size)."""
    c = (np.arange(size) + 0.5) / size
    y, x = np.meshgrid(c, c, indexing="ij")
    return x, y


def _pattern(albedo: np.ndarray, roughness: np.ndarray, tile_m: tuple[float, float]) -> Pattern:
    return Pattern(np.clip(albedo, 0.0, 1.0).astype(np.float32),
                   np.clip(roughness, 0.0, 1.0)[..., None].astype(np.float32), tile_m)


def wood(color, dark: float, ring_period_m: float, roughness: float, seed: int,
         size: int = TEXTURE_SIZE) -> Pattern:
    """Flat-sawn wood over a 0.5 m tile: growth rings along v (a whole number of rings close to
    ``ring_period_m`` apart) distorted by smooth noise, latewood ``dark`` x the colour, fine
    streaks along u; latewood slightly rougher."""
    rng = np.random.default_rng(seed)
    tile = 0.5
    rings = max(1, round(tile / ring_period_m))
    x, y = _grid(size)
    warp = 0.8 * periodic_noise(rng, size, (2.0, 3.0)) + 0.15 * periodic_noise(rng, size, (8.0, 12.0))
    phase = (y * rings + warp) % 1.0
    late = np.clip((phase - 0.55) / 0.3, 0.0, 1.0) ** 1.5
    streaks = 0.08 * periodic_noise(rng, size, (3.0, 90.0))
    shade = (1.0 - late * (1.0 - dark)) * (1.0 + streaks)
    albedo = np.asarray(color, float)[None, None, :] * shade[..., None]
    return _pattern(albedo, roughness * (1.0 + 0.25 * late), (tile, tile))


def parquet(color, plank_width_m: float, plank_length_m: float, variation: float,
            roughness: float, seed: int, size: int = TEXTURE_SIZE) -> Pattern:
    """Eight columns of planks ``plank_width_m`` wide, two planks ``plank_length_m`` long per
    column and tile, each column shifted randomly; per-plank brightness in 1 +- ``variation``,
    grain streaks, 2 mm dark seams (rough)."""
    rng = np.random.default_rng(seed)
    cols, rows = 8, 2
    tile = (cols * plank_width_m, rows * plank_length_m)
    x, y = _grid(size)
    col = np.minimum((x * cols).astype(int), cols - 1)
    shift = rng.uniform(0.0, 1.0, cols)
    along = (y * rows + shift[col]) % rows
    plank = col * rows + np.minimum(along.astype(int), rows - 1)
    gain = 1.0 + variation * rng.uniform(-1.0, 1.0, cols * rows)
    seam_u = np.abs((x * cols) % 1.0 - 0.5) * plank_width_m > 0.5 * plank_width_m - 0.001
    seam_v = np.abs(along % 1.0 - 0.5) * plank_length_m > 0.5 * plank_length_m - 0.001
    seam = seam_u | seam_v
    streaks = 0.1 * periodic_noise(rng, size, (60.0, 2.0))
    shade = gain[plank] * (1.0 + streaks) * np.where(seam, 0.45, 1.0)
    albedo = np.asarray(color, float)[None, None, :] * shade[..., None]
    return _pattern(albedo, np.where(seam, 0.9, roughness), tile)


def tiles(color, grout_color, tile_size_m: float, grout_width_m: float, variation: float,
          roughness: float, grout_roughness: float, seed: int, size: int = TEXTURE_SIZE) -> Pattern:
    """A 4 x 4 grid of square tiles ``tile_size_m`` apart (centre to centre) with grout lines
    ``grout_width_m`` wide; per-tile brightness in 1 +- ``variation``."""
    rng = np.random.default_rng(seed)
    n = 4
    x, y = _grid(size)
    half_gap = 0.5 * grout_width_m / tile_size_m
    fx, fy = (x * n) % 1.0, (y * n) % 1.0
    grout = (np.minimum(fx, 1.0 - fx) < half_gap) | (np.minimum(fy, 1.0 - fy) < half_gap)
    index = np.minimum((y * n).astype(int), n - 1) * n + np.minimum((x * n).astype(int), n - 1)
    gain = 1.0 + variation * rng.uniform(-1.0, 1.0, n * n)
    tile_rgb = np.asarray(color, float)[None, None, :] * gain[index][..., None]
    albedo = np.where(grout[..., None], np.asarray(grout_color, float)[None, None, :], tile_rgb)
    tile = n * tile_size_m
    return _pattern(albedo, np.where(grout, grout_roughness, roughness), (tile, tile))


def fabric(color, thread_period_m: float, contrast: float, roughness: float, seed: int,
           size: int = TEXTURE_SIZE) -> Pattern:
    """Plain weave of 32 x 32 threads ``thread_period_m`` apart: warp threads (along v) show
    where (i + j) is even, weft elsewhere; warp 1 + contrast / 2, weft 1 - contrast / 2, a
    rounded thread profile and fuzz noise."""
    rng = np.random.default_rng(seed)
    n = 32
    x, y = _grid(size)
    i, j = (x * n).astype(int), (y * n).astype(int)
    warp_up = (i + j) % 2 == 0
    across = np.where(warp_up, (x * n) % 1.0, (y * n) % 1.0)
    profile = 0.75 + 0.25 * np.sin(np.pi * across)
    gain = np.where(warp_up, 1.0 + contrast / 2, 1.0 - contrast / 2)
    fuzz = 0.06 * periodic_noise(rng, size, (40.0, 40.0))
    albedo = np.asarray(color, float)[None, None, :] * (gain * profile * (1.0 + fuzz))[..., None]
    tile = n * thread_period_m
    return _pattern(albedo, np.full((size, size), roughness), (tile, tile))


def env_directions(height: int) -> np.ndarray:
    """(H, 2H, 3) unit directions of the pixel centres of an equirectangular map in Mitsuba's
    envmap layout (= OpenEXR lat-long): row 0 looks up (+Y), u = 0.25 is +X, u = 0.5 is +Z."""
    v = (np.arange(height) + 0.5) / height
    u = (np.arange(2 * height) + 0.5) / (2 * height)
    theta, phi = np.meshgrid(np.pi * v, 2.0 * np.pi * u, indexing="ij")
    return np.stack([np.sin(theta) * np.sin(phi), np.cos(theta), -np.sin(theta) * np.cos(phi)], axis=-1)


def sun_direction(elevation_deg: float, azimuth_deg: float) -> np.ndarray:
    """Unit vector towards the sun: azimuth 0 = +Z, 90 = +X; elevation above the XZ plane."""
    e, a = math.radians(elevation_deg), math.radians(azimuth_deg)
    return np.array([math.cos(e) * math.sin(a), math.sin(e), math.cos(e) * math.cos(a)])


def sky(zenith, horizon, ground, sun_elevation_deg: float, sun_azimuth_deg: float,
        sun_radiance: float, height: int = SKY_HEIGHT) -> np.ndarray:
    """(H, 2H, 3) float32 clear-sky radiance: horizon-to-zenith gradient, ground below the
    horizon (softly blended), a warm glow around the sun and a disk of ``sun_radiance``."""
    d = env_directions(height)
    up = d[..., 1:2]
    t = np.sqrt(np.clip(up, 0.0, 1.0))
    sky_rgb = (1.0 - t) * np.asarray(horizon, float) + t * np.asarray(zenith, float)
    blend = np.clip(up / 0.02 + 0.5, 0.0, 1.0)
    rgb = blend * sky_rgb + (1.0 - blend) * np.asarray(ground, float)
    cos_sun = np.clip(d @ sun_direction(sun_elevation_deg, sun_azimuth_deg), -1.0, 1.0)[..., None]
    angle = np.degrees(np.arccos(cos_sun))
    glow = 0.02 * sun_radiance * np.exp(-angle / 8.0) * blend
    disk = np.where(angle < SUN_RADIUS_DEG, sun_radiance, 0.0)
    return (rgb + (glow + disk) * np.array([1.0, 0.92, 0.8])).astype(np.float32)
