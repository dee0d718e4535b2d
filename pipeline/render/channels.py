"""Channel layout of the feature integrator's film (after the film's own R, G, B)."""
from __future__ import annotations

#: Feature name -> channel suffixes, in output order (colour first).
FEATURES: dict[str, tuple[str, ...]] = {
    "color": ("R", "G", "B"),
    "albedo": ("R", "G", "B"),
    "normal": ("X", "Y", "Z"),
    "depth": ("T",),
    "visibility": ("V",),
}
CHANNELS: list[str] = [f"{name}.{c}" for name, cs in FEATURES.items() for c in cs]
#: AOV channels after the film's R, G, B (the colour's first moment): features, then every
#: channel's second moment.
AOV_CHANNELS: list[str] = CHANNELS[3:] + [f"m2.{c}" for c in CHANNELS]
INTEGRATOR_NAME = "mcdp_features"
