"""Plain-data result of a USD -> Mitsuba conversion (numpy arrays and dicts, no Mitsuba
objects, so it pickles and can be built into any number of independent scenes)."""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from schemas.perturbation import CameraSample


@dataclass(frozen=True, eq=False)
class MeshData:
    """Triangle mesh in Mitsuba world space (metres, Y up), bound to one material slot.

    ``positions`` (V, 3) float32, ``faces`` (F, 3) uint32 (counter-clockwise = front),
    ``normals`` (V, 3) float32 unit vectors or None (flat shading)."""

    slot: str
    positions: np.ndarray
    faces: np.ndarray
    normals: np.ndarray | None = None


@dataclass(frozen=True)
class SceneCamera:
    """The stage's camera: position and look-at target in metres, horizontal fov in degrees,
    film aspect width/height (horizontalAperture / verticalAperture)."""

    origin: tuple[float, float, float]
    target: tuple[float, float, float]
    up: tuple[float, float, float]
    fov_deg: float
    aspect: float

    def sample(self) -> CameraSample:
        """The camera as a perturbation ``CameraSample``."""
        return CameraSample(origin=list(self.origin), target=list(self.target),
                            up=list(self.up), fov_deg=self.fov_deg)


@dataclass
class ConvertedScene:
    """A converted stage. ``scene_dict`` holds, in this order, one ``principled`` BSDF dict per
    material slot (keyed by the slot name), then shapes (``MeshData``) and emitter dicts (their
    ``to_world`` as 4x4 numpy arrays); no sensor, no integrator. ``camera`` is None when the stage
    has no camera; ``meters_per_unit`` and ``up_axis`` are the stage's (geometry is already
    converted to metres, Y up)."""

    scene_dict: dict[str, dict | MeshData]
    camera: SceneCamera | None
    slots: list[str]
    warnings: list[str] = field(default_factory=list)
    meters_per_unit: float = 1.0
    up_axis: str = "Y"
