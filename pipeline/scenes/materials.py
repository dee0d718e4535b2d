"""Material family samples (``schemas.perturbation``) -> slot states: procedural textures for
wood, parquet, tiles and fabric (UV units taken as metres), constants for diffuse, metal and
glass. States are cached by sample, so re-applying a perturbation does not regenerate them."""
from __future__ import annotations

import math
from functools import lru_cache

import numpy as np
from pydantic import TypeAdapter

from pipeline.scenes import procedural
from pipeline.scenes.slots import SlotState, constant
from schemas.perturbation import (
    DiffuseSample,
    FabricSample,
    GlassSample,
    MaterialSample,
    MetalSample,
    ParquetSample,
    TilesSample,
    WoodSample,
)

_ADAPTER = TypeAdapter(MaterialSample)


def uv_map(tile_m: tuple[float, float], angle_deg: float = 0.0) -> np.ndarray:
    """3x3 affine map from UVs in metres to texture coordinates of a ``tile_m`` tile, rotated by
    ``angle_deg`` in the UV plane."""
    c, s = math.cos(math.radians(angle_deg)), math.sin(math.radians(angle_deg))
    return np.diag([1.0 / tile_m[0], 1.0 / tile_m[1], 1.0]) @ np.array([[c, s, 0.0], [-s, c, 0.0],
                                                                       [0.0, 0.0, 1.0]])


def _textured(pattern: procedural.Pattern, metallic: float, angle_deg: float = 0.0) -> SlotState:
    to_uv = uv_map(pattern.tile_m, angle_deg)
    return SlotState(base_color=(pattern.albedo, to_uv), roughness=(pattern.roughness, to_uv),
                     metallic=constant(metallic))


def _state(sample) -> SlotState:
    if isinstance(sample, (DiffuseSample, MetalSample)):
        return SlotState(base_color=constant(sample.base_color), roughness=constant(sample.roughness),
                         metallic=constant(sample.metallic))
    if isinstance(sample, GlassSample):
        return SlotState(base_color=constant(sample.tint), roughness=constant(sample.roughness),
                         metallic=constant(0.0), spec_trans=1.0, eta=sample.ior)
    if isinstance(sample, WoodSample):
        pattern = procedural.wood(sample.base_color, sample.dark, sample.ring_period_m,
                                  sample.roughness, sample.texture_seed)
        return _textured(pattern, 0.0, sample.grain_angle_deg)
    if isinstance(sample, ParquetSample):
        return _textured(procedural.parquet(sample.base_color, sample.plank_width_m,
                                            sample.plank_length_m, sample.variation,
                                            sample.roughness, sample.texture_seed), 0.0)
    if isinstance(sample, TilesSample):
        return _textured(procedural.tiles(sample.base_color, sample.grout_color, sample.tile_size_m,
                                          sample.grout_width_m, sample.variation, sample.roughness,
                                          sample.grout_roughness, sample.texture_seed), 0.0)
    if isinstance(sample, FabricSample):
        return _textured(procedural.fabric(sample.base_color, sample.thread_period_m,
                                           sample.contrast, sample.roughness, sample.texture_seed), 0.0)
    raise TypeError(f"unknown material sample {type(sample).__name__}")


@lru_cache(maxsize=64)
def _cached(sample_json: str) -> SlotState:
    return _state(_ADAPTER.validate_json(sample_json))


def slot_state(sample: MaterialSample) -> SlotState:
    """The slot state of a material family sample."""
    return _cached(sample.model_dump_json())

