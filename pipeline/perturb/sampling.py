"""Perturbation i of a space is a pure function of (space, space.seed, i).

Each index gets its own ``numpy.random.SeedSequence(space.seed, spawn_key=(i,))``, so the result
is identical on any worker, in any order, whatever ``space.count`` is.
"""
from __future__ import annotations

import numpy as np

from schemas.perturbation import CameraSample, MaterialSample, Perturbation
from schemas.spec import PerturbationSpace

_CAMERA, _MATERIALS, _RENDER = 0, 1, 2  # independent sub-streams of one item


def _stream(space_seed: int, index: int, purpose: int) -> np.random.SeedSequence:
    return np.random.SeedSequence(space_seed, spawn_key=(index, purpose))


def _weighted_choice(rng: np.random.Generator, weights: list[float]) -> int:
    w = np.asarray(weights, dtype=np.float64)
    return int(rng.choice(len(w), p=w / w.sum()))


def _uniform(rng: np.random.Generator, lo, hi) -> list[float]:
    return [float(v) for v in rng.uniform(np.asarray(lo, float), np.asarray(hi, float))]


def sample_perturbation(space: PerturbationSpace, index: int) -> Perturbation:
    """Sample perturbation ``index`` (0-based) of ``space``: camera box by weight, origin uniform
    in it, one hotspot uniformly, fov uniform in degrees, then per material slot (sorted by name)
    a family by weight and its parameters."""
    rng = np.random.default_rng(_stream(space.seed, index, _CAMERA))
    box = space.camera_boxes[_weighted_choice(rng, [b.weight for b in space.camera_boxes])]
    origin = _uniform(rng, box.min, box.max)
    target = [float(v) for v in space.hotspots[int(rng.integers(len(space.hotspots)))]]
    fov = float(rng.uniform(space.fov_deg.min, space.fov_deg.max))
    camera = CameraSample(origin=origin, target=target, up=list(space.up), fov_deg=fov)

    rng = np.random.default_rng(_stream(space.seed, index, _MATERIALS))
    materials = {}
    for slot in sorted(space.materials):
        choices = space.materials[slot].choices
        fam = choices[_weighted_choice(rng, [c.weight for c in choices])]
        color = _uniform(rng, fam.color_min, fam.color_max)
        rough = float(rng.uniform(fam.roughness.min, fam.roughness.max))
        materials[slot] = MaterialSample(family=fam.family, base_color=color, roughness=rough,
                                         metallic=1.0 if fam.family == "metal" else 0.0)
    return Perturbation(index=index, seed=render_seeds(space.seed, index, 1)[0], camera=camera,
                        materials=materials)


def render_seeds(space_seed: int, index: int, n: int) -> list[int]:
    """``n`` independent 31-bit render seeds for item ``index`` (one per render pass)."""
    words = _stream(space_seed, index, _RENDER).generate_state(n, dtype=np.uint32)
    return [int(w >> 1) for w in words]
