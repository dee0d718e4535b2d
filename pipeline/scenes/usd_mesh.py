"""UsdGeom.Mesh -> world-space triangles: fan triangulation of any polygon counts, holeIndices
dropped, leftHanded / mirrored winding fixed, vertex, faceVarying, uniform and constant normals
(indexed primvars flattened). Faces must be convex (fan triangulation)."""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from pxr import Usd, UsdGeom

from pipeline.scenes.converted import MeshData


@dataclass(frozen=True, eq=False)
class Triangles:
    """Triangulated mesh: ``positions`` (E, 3) and ``normals`` (E, 3) or None per element (a
    point when normals are per point or absent, a face corner otherwise), ``tris`` (T, 3)
    element indices, counter-clockwise; ``tri_face`` (T,) the USD face each triangle comes from."""

    positions: np.ndarray
    normals: np.ndarray | None
    tris: np.ndarray
    tri_face: np.ndarray


def _array(value, dtype, width: int | None = None) -> np.ndarray:
    arr = np.asarray(value if value is not None else [], dtype=dtype)
    return arr.reshape(-1, width) if width else arr.reshape(-1)


def _fan(counts: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Corner triplets (T, 3) of the fan triangulation of faces with ``counts`` corners, and the
    face of each triangle."""
    starts = np.concatenate([[0], np.cumsum(counts)[:-1]])
    ntri = np.maximum(counts - 2, 0)
    tri_face = np.repeat(np.arange(len(counts)), ntri)
    first_tri = np.cumsum(ntri) - ntri
    k = np.arange(int(ntri.sum())) - np.repeat(first_tri, ntri) + 1
    c0 = starts[tri_face]
    return np.stack([c0, c0 + k, c0 + k + 1], axis=1), tri_face


def _normals(mesh: UsdGeom.Mesh, time: Usd.TimeCode) -> tuple[np.ndarray | None, str]:
    primvar = UsdGeom.PrimvarsAPI(mesh).GetPrimvar("normals")
    if primvar and primvar.HasAuthoredValue():
        return _array(primvar.ComputeFlattened(time), np.float64, 3), primvar.GetInterpolation()
    values = mesh.GetNormalsAttr().Get(time)
    if values is None or len(values) == 0:
        return None, ""
    return _array(values, np.float64, 3), mesh.GetNormalsInterpolation()


#: Normal interpolations that need one vertex per face corner.
PER_CORNER = (UsdGeom.Tokens.faceVarying, UsdGeom.Tokens.uniform, UsdGeom.Tokens.constant)


def _corner_source(interp: str, counts: np.ndarray) -> np.ndarray:
    """Index into the normals array for each face corner."""
    n_corners = int(counts.sum())
    if interp == UsdGeom.Tokens.faceVarying:
        return np.arange(n_corners)
    if interp == UsdGeom.Tokens.uniform:
        return np.repeat(np.arange(len(counts)), counts)
    return np.zeros(n_corners, dtype=np.int64)


def triangulate(mesh: UsdGeom.Mesh, world: np.ndarray, time: Usd.TimeCode,
                warnings: list[str]) -> Triangles | None:
    """Triangles of ``mesh`` transformed by the 4x4 column-vector matrix ``world`` (USD local ->
    Mitsuba world, metres). Returns None (with a warning) for an empty or malformed mesh."""
    path = mesh.GetPath()
    points = _array(mesh.GetPointsAttr().Get(time), np.float64, 3)
    counts = _array(mesh.GetFaceVertexCountsAttr().Get(time), np.int64)
    indices = _array(mesh.GetFaceVertexIndicesAttr().Get(time), np.int64)
    in_range = len(indices) == 0 or (indices.min() >= 0 and indices.max() < len(points))
    if counts.sum() != len(indices) or not in_range:
        warnings.append(f"mesh {path}: faceVertexCounts/faceVertexIndices do not match its "
                        f"{len(points)} points; mesh skipped")
        return None
    if np.any(counts < 3):
        warnings.append(f"mesh {path}: {int(np.sum(counts < 3))} faces with fewer than 3 "
                        "vertices dropped")
    corners, tri_face = _fan(counts)
    holes = _array(mesh.GetHoleIndicesAttr().Get(time), np.int64)
    if len(holes):
        keep = ~np.isin(tri_face, holes)
        corners, tri_face = corners[keep], tri_face[keep]
    if len(corners) == 0:
        warnings.append(f"mesh {path}: no triangles; mesh skipped")
        return None
    linear = world[:3, :3]
    if (mesh.GetOrientationAttr().Get(time) == UsdGeom.Tokens.leftHanded) != (np.linalg.det(linear) < 0):
        corners = corners[:, [0, 2, 1]]

    normals, interp = _normals(mesh, time)
    expected = {UsdGeom.Tokens.faceVarying: len(indices), UsdGeom.Tokens.uniform: len(counts),
                UsdGeom.Tokens.constant: 1}.get(interp, len(points))
    if normals is not None and len(normals) != expected:
        warnings.append(f"mesh {path}: {len(normals)} {interp} normals, expected {expected}; "
                        "normals ignored (flat shading)")
        normals = None
    if normals is not None and interp in PER_CORNER:  # unweld: one element per face corner
        positions, normals, element = points[indices], normals[_corner_source(interp, counts)], corners
    else:
        positions, element = points, indices[corners]

    positions = positions @ linear.T + world[:3, 3]
    if normals is not None:
        normals = normals @ np.linalg.inv(linear)
        length = np.linalg.norm(normals, axis=1, keepdims=True)
        if np.any(~np.isfinite(length) | (length < 1e-12)):
            warnings.append(f"mesh {path}: zero or non-finite normals; normals ignored (flat shading)")
            normals = None
        else:
            normals = normals / length
    return Triangles(positions, normals, element, tri_face)


def split_by_slot(tri: Triangles, face_slot: np.ndarray, slots: list[str]) -> list[MeshData]:
    """One compact ``MeshData`` per slot used: ``face_slot`` (F,) indexes ``slots`` per USD face."""
    out = []
    tri_slot = face_slot[tri.tri_face]
    for i, slot in enumerate(slots):
        sel = tri.tris[tri_slot == i]
        if len(sel) == 0:
            continue
        used, inverse = np.unique(sel.ravel(), return_inverse=True)
        normals = None if tri.normals is None else tri.normals[used].astype(np.float32)
        out.append(MeshData(slot, tri.positions[used].astype(np.float32),
                            inverse.reshape(-1, 3).astype(np.uint32), normals))
    return out
