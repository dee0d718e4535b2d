"""What a denoising network reads, defined once: each feature set's raw buffers and the
auxiliary features (name -> channels, in network-input order) computed from them, and the colour
encodings (name -> their colour features). ``TrainingConfig`` takes its choices from these
tables; preprocessing, checkpoints (their feature layout), the shipped models and their cards,
and `mcdp denoise` (which model the layers allow) read them.
"""
from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class FeatureSet:
    """``buffers``: the raw buffers (name -> (H, W, C)) a network of this set reads; ``aux``:
    the features after the colour's, name -> channels, in channel order."""

    buffers: tuple[str, ...]
    aux: dict[str, int]


#: Feature sets, the richest first: 'full', every pipeline buffer with its variance;
#: 'albedo_normal', colour, albedo and normal only (what every renderer writes).
FEATURE_SETS: dict[str, FeatureSet] = {
    "full": FeatureSet(
        buffers=("color", "color_var", "albedo", "albedo_var", "normal", "normal_var", "depth", "visibility",
                 "visibility_var"),
        aux={"albedo": 3, "normal": 3, "depth_highpass": 1, "visibility": 1, "color_relvar": 1, "albedo_relvar": 1,
             "visibility_relvar": 1, "normal_var": 1}),
    "albedo_normal": FeatureSet(buffers=("color", "albedo", "normal"), aux={"albedo": 3, "normal": 3}),
}
#: Colour encodings -> their features (name -> channels): 'log' log(1 + c), 'gamma' c^(1/2.2),
#: 'decomposed' clamp(c, 0, 1) and log(max(c, 1)).
COLOR_FEATURES: dict[str, dict[str, int]] = {
    "log": {"log_color": 3},
    "gamma": {"gamma_color": 3},
    "decomposed": {"color_low": 3, "color_high_log": 3},
}


def feature_layout(color_features: str, feature_set: str = "full") -> dict[str, int]:
    """Feature name -> channels, in network-input order."""
    return {**COLOR_FEATURES[color_features], **FEATURE_SETS[feature_set].aux}
