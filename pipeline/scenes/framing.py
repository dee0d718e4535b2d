"""Scene bounds and a camera that frames them, for stages without a camera."""
from __future__ import annotations

import math

import numpy as np

from pipeline.scenes.converted import ConvertedScene, InstancesData, MeshData, SceneCamera, ShapeGroupData

#: View direction of the framing camera (from the target towards the camera), normalised.
FRAMING_DIRECTION = np.array([1.0, 0.7, 1.4]) / np.linalg.norm([1.0, 0.7, 1.4])


def scene_bounds(conv: ConvertedScene) -> tuple[np.ndarray, np.ndarray] | None:
    """(min, max) corners (3,) in metres of all meshes and instances, or None without geometry."""
    points = [m.positions for m in conv.scene_dict.values() if isinstance(m, MeshData)]
    for entry in conv.scene_dict.values():
        if isinstance(entry, InstancesData):
            group = conv.scene_dict[entry.group]
            assert isinstance(group, ShapeGroupData)
            local = np.concatenate([m.positions for m in group.meshes.values()])
            corners = np.array([[x, y, z, 1.0] for x in (local[:, 0].min(), local[:, 0].max())
                                for y in (local[:, 1].min(), local[:, 1].max())
                                for z in (local[:, 2].min(), local[:, 2].max())])
            points.append((entry.to_worlds @ corners.T).transpose(0, 2, 1)[..., :3].reshape(-1, 3))
    if not points:
        return None
    allp = np.concatenate(points)
    return allp.min(axis=0), allp.max(axis=0)


def framing_camera(conv: ConvertedScene, fov_deg: float = 45.0) -> SceneCamera:
    """A camera looking at the centre of the scene bounds from above and to the front-right,
    far enough that the bounding sphere fits the (horizontal) field of view."""
    bounds = scene_bounds(conv)
    lo, hi = bounds if bounds is not None else (np.full(3, -1.0), np.full(3, 1.0))
    center = 0.5 * (lo + hi)
    radius = max(float(np.linalg.norm(hi - lo)) / 2.0, 1e-3)
    distance = 1.1 * radius / math.sin(math.radians(fov_deg) / 2.0)
    origin = center + distance * FRAMING_DIRECTION
    return SceneCamera(origin=tuple(map(float, origin)), target=tuple(map(float, center)),
                       up=(0.0, 1.0, 0.0), fov_deg=fov_deg, aspect=1.0)
