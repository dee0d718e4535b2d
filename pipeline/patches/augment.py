"""Post-rendering augmentation (Vogels 2016, §6.4): colour swapping, horizontal mirroring, normal swapping,
optionally quarter-turn rotations.

Buffers are dicts name -> (..., H, W, C) float32 arrays (an image (H, W, C) or a stack of patches
(N, P, P, C)); ``reference`` may be one of the keys. Every buffer is mirrored and rotated together;
the RGB permutation goes to colour, albedo, their variances and the reference; the XYZ permutation
goes to the normal and its variance. Normals are world space, so mirroring and rotating the image
leave their components alone (the camera, not the scene, turns).
"""
from __future__ import annotations

from dataclasses import asdict, dataclass

import numpy as np

#: Buffers whose channels are RGB and share one permutation.
RGB_BUFFERS: tuple[str, ...] = ("color", "color_var", "albedo", "albedo_var", "reference")
#: Buffers whose channels are XYZ and share one permutation.
XYZ_BUFFERS: tuple[str, ...] = ("normal", "normal_var")


@dataclass(frozen=True)
class Augmentation:
    """One draw: ``rgb`` and ``xyz`` are channel permutations (output channel i = input channel
    perm[i]); ``mirror`` flips the width axis; then ``quarter_turns`` rotates by 90 degrees that
    many times (``np.rot90`` over the (H, W) axes)."""

    rgb: tuple[int, int, int] = (0, 1, 2)
    mirror: bool = False
    xyz: tuple[int, int, int] = (0, 1, 2)
    quarter_turns: int = 0


def sample_augmentation(rng: np.random.Generator, rotate: bool = False) -> Augmentation:
    """Uniform over the 6 x 2 x 6 combinations (x 4 rotations when ``rotate``)."""
    rgb = tuple(int(i) for i in rng.permutation(3))
    mirror = bool(rng.integers(2))
    xyz = tuple(int(i) for i in rng.permutation(3))
    turns = int(rng.integers(4)) if rotate else 0
    return Augmentation(rgb=rgb, mirror=mirror, xyz=xyz, quarter_turns=turns)


def apply_augmentation(buffers: dict[str, np.ndarray], aug: Augmentation) -> dict[str, np.ndarray]:
    """New dict with ``aug`` applied to every image (..., P, P, C); per-patch values of fewer
    dimensions (a patch's ``exposure``) pass unchanged. The inputs are not modified."""
    out = {}
    for name, arr in buffers.items():
        if arr.ndim < 3:
            out[name] = arr
            continue
        if name in RGB_BUFFERS:
            arr = arr[..., list(aug.rgb)]
        elif name in XYZ_BUFFERS:
            arr = arr[..., list(aug.xyz)]
        if aug.mirror:
            arr = arr[..., ::-1, :]
        if aug.quarter_turns:
            arr = np.rot90(arr, aug.quarter_turns, axes=(-3, -2))
        out[name] = np.ascontiguousarray(arr)
    return out


def augment(buffers: dict[str, np.ndarray], rng: np.random.Generator,
            rotate: bool = False) -> tuple[dict[str, np.ndarray], Augmentation]:
    """Draw one augmentation from ``rng``, apply it; returns (augmented buffers, what was applied)."""
    aug = sample_augmentation(rng, rotate)
    return apply_augmentation(buffers, aug), aug


@dataclass
class AugmentationStats:
    """Counts of applied augmentations, for the patch store's attrs."""

    count: int = 0
    mirrored: int = 0
    rgb_permuted: int = 0
    xyz_permuted: int = 0
    rotated: int = 0

    def add(self, aug: Augmentation) -> None:
        self.count += 1
        self.mirrored += aug.mirror
        self.rgb_permuted += aug.rgb != (0, 1, 2)
        self.xyz_permuted += aug.xyz != (0, 1, 2)
        self.rotated += aug.quarter_turns != 0

    def as_dict(self) -> dict:
        return asdict(self)
