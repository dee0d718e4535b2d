"""Perturbation i of a space is a pure function of (space, space.seed, i, attempt).

Each (index, purpose) gets its own stream (``pipeline.core.seeds``), and re-sample attempt
k > 0 of pruning its own too, so the
result is identical on any worker, in any order, however many items a dataset takes. Purposes are
independent sub-streams (camera, materials, render seeds, environment, transforms, lights,
preview), so adding a dimension to a space never changes the values of the others.
"""
from __future__ import annotations

from typing import Any, get_args

import numpy as np
from pxr import UsdLux
from pydantic import BaseModel

from pipeline.core.seeds import Purpose, perturbation_stream
from schemas.perturbation import (
    CameraSample,
    EnvironmentSample,
    LightSample,
    MaterialSample,
    Perturbation,
    SceneEnvironmentSample,
    TransformSample,
)
from schemas.spec import PerturbationSpace, Range


def _by_family(union) -> dict[str, type[BaseModel]]:
    """``family`` tag -> sample model of an ``Annotated[A | B | ..., Field(discriminator)]``."""
    return {m.model_fields["family"].default: m for m in get_args(get_args(union)[0])}


_MATERIAL_SAMPLES = _by_family(MaterialSample)
_ENV_SAMPLES = _by_family(EnvironmentSample)


def _rng(space: PerturbationSpace, index: int, purpose: Purpose, attempt: int) -> np.random.Generator:
    return np.random.default_rng(perturbation_stream(space.seed, index, purpose, attempt))


def _weighted_choice(rng: np.random.Generator, weights: list[float]) -> int:
    w = np.asarray(weights, dtype=np.float64)
    return int(rng.choice(len(w), p=w / w.sum()))


def _uniform(rng: np.random.Generator, lo, hi) -> list[float]:
    return [float(v) for v in rng.uniform(np.asarray(lo, float), np.asarray(hi, float))]


def _draw(rng: np.random.Generator, family: BaseModel, target: type[BaseModel]) -> dict[str, Any]:
    """Values of one family's sample, drawn in the family's field order: each ``Range`` field
    uniformly, each ``<name>_min`` / ``<name>_max`` colour pair uniformly per channel (``color``
    becomes ``base_color`` where the sample has no ``color``), then a texture seed when the
    sample has one."""
    values: dict[str, Any] = {"family": family.family}
    fields = target.model_fields
    for name in type(family).model_fields:
        value = getattr(family, name)
        if isinstance(value, Range):
            values[name] = float(rng.uniform(value.min, value.max))
        elif name.endswith("_min"):
            base = name[:-4]
            key = base if base in fields else "base_color"
            values[key] = _uniform(rng, value, getattr(family, base + "_max"))
    if "texture_seed" in fields:
        values["texture_seed"] = int(rng.integers(2 ** 31))
    return values


def _sample(models: dict[str, type[BaseModel]], family: BaseModel, rng: np.random.Generator,
            **extra) -> BaseModel:
    model = models[family.family]
    return model(**_draw(rng, family, model), **extra)


def _camera(space: PerturbationSpace, rng: np.random.Generator) -> CameraSample:
    weights = [b.weight * (b.volume() if space.box_choice == "volume" else 1.0) for b in space.camera_boxes]
    box_index = _weighted_choice(rng, weights)
    box = space.camera_boxes[box_index]
    origin = _uniform(rng, box.min, box.max)
    hotspot = int(rng.integers(len(space.hotspots)))
    fov = float(rng.uniform(space.fov_deg.min, space.fov_deg.max))
    roll = float(rng.uniform(space.roll_deg.min, space.roll_deg.max))
    return CameraSample(origin=origin, target=[float(v) for v in space.hotspots[hotspot]],
                        up=list(space.up), fov_deg=fov, roll_deg=roll, box=box_index, hotspot=hotspot)


def sample_perturbation(space: PerturbationSpace, index: int, attempt: int = 0) -> Perturbation:
    """Sample perturbation ``index`` (0-based) of ``space`` (``attempt`` > 0: a pruning
    re-sample). Camera: a box by weight (or weight x volume), origin uniform in it, one hotspot
    uniformly, fov and roll uniform in degrees. Per material slot (sorted by name) a family by
    weight and its parameters; then the environment, prim transforms and lights (sorted)."""
    camera = _camera(space, _rng(space, index, Purpose.CAMERA, attempt))

    rng = _rng(space, index, Purpose.MATERIALS, attempt)
    materials = {}
    for slot in sorted(space.materials):
        choices = space.materials[slot].choices
        family = choices[_weighted_choice(rng, [c.weight for c in choices])]
        materials[slot] = _sample(_MATERIAL_SAMPLES, family, rng)

    environment = None
    if space.environment is not None:
        env = space.environment
        rng = _rng(space, index, Purpose.ENVIRONMENT, attempt)
        rotation = float(rng.uniform(env.rotation_deg.min, env.rotation_deg.max))
        intensity = float(rng.uniform(env.intensity.min, env.intensity.max))
        if env.choices:
            family = env.choices[_weighted_choice(rng, [c.weight for c in env.choices])]
            environment = _sample(_ENV_SAMPLES, family, rng, rotation_deg=rotation, intensity=intensity)
        else:
            environment = SceneEnvironmentSample(rotation_deg=rotation, intensity=intensity)

    rng = _rng(space, index, Purpose.TRANSFORMS, attempt)
    transforms = {}
    for prim in sorted(space.transforms):
        t = space.transforms[prim]
        transforms[prim] = TransformSample(rotate_deg=float(rng.uniform(t.rotate_deg.min, t.rotate_deg.max)),
                                           translate=_uniform(rng, t.translate_min, t.translate_max))

    rng = _rng(space, index, Purpose.LIGHTS, attempt)
    lights = {}
    for prim in sorted(space.lights):
        v = space.lights[prim]
        scale = float(rng.uniform(v.intensity_scale.min, v.intensity_scale.max))
        if v.temperature_k is None:
            lights[prim] = LightSample(scale=scale)
        else:
            kelvin = float(rng.uniform(v.temperature_k.min, v.temperature_k.max))
            tint = [float(c) for c in UsdLux.BlackbodyTemperatureAsRgb(kelvin)]
            lights[prim] = LightSample(scale=scale, tint=tint, temperature_k=kelvin)

    return Perturbation(index=index, seed=render_seeds(space.seed, index, 1)[0], attempt=attempt,
                        camera=camera, materials=materials, environment=environment,
                        transforms=transforms, lights=lights)


def render_seeds(space_seed: int, index: int, n: int) -> list[int]:
    """``n`` independent 31-bit render seeds for item ``index`` (one per render pass)."""
    words = perturbation_stream(space_seed, index, Purpose.RENDER).generate_state(n, dtype=np.uint32)
    return [int(w >> 1) for w in words]


def preview_seed(space_seed: int, index: int, attempt: int) -> int:
    """31-bit seed of the pruning preview of (index, attempt)."""
    stream = perturbation_stream(space_seed, index, Purpose.PREVIEW, attempt)
    return int(stream.generate_state(1, dtype=np.uint32)[0] >> 1)

