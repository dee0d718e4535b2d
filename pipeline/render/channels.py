"""Channel layout of the feature integrator's film (after the film's own R, G, B)."""
from __future__ import annotations

from pipeline.store.item import CHANNEL_SUFFIXES

#: Feature name -> channel suffixes, in output order (colour first).
FEATURES: dict[str, tuple[str, ...]] = CHANNEL_SUFFIXES
CHANNELS: list[str] = [f"{name}.{c}" for name, cs in FEATURES.items() for c in cs]
#: The integrator's AOVs (after the colour): the first-vertex features.
AOV_CHANNELS: list[str] = CHANNELS[3:]
INTEGRATOR_NAME = "mcdp_features"
