"""Polygons -> world-space triangles: any polygon counts (convex faces fanned, concave ones ear
clipped), holeIndices dropped, leftHanded / mirrored winding fixed, normals, UVs and colours of
any interpolation (vertex, varying, faceVarying, uniform, constant; indexed primvars flattened).
Meshes without UVs get box-projected UVs in metres (the dominant axis of each triangle); smooth
surfaces (subdivided or skinned) get area-weighted vertex normals. Non-finite points or normals
are errors naming the prim."""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from pxr import Sdf, Usd, UsdGeom

from pipeline.scenes.converted import MeshData
from pipeline.scenes.errors import SceneError

#: Names tried, in order, for the UV primvar when the material names none.
UV_NAMES = ("st", "st0", "st_0", "UVMap", "uv", "map1")
_TEXCOORD_TYPES = (Sdf.ValueTypeNames.TexCoord2fArray, Sdf.ValueTypeNames.Float2Array,
                   Sdf.ValueTypeNames.TexCoord2dArray, Sdf.ValueTypeNames.Double2Array)


@dataclass(frozen=True, eq=False)
class Polygons:
    """A polygon mesh in prim-local coordinates: ``points`` (P, 3), ``counts`` (F,) corners per
    face, ``indices`` (C,) point per corner, optional ``normals`` (N, 3) and ``uvs`` (U, 2) (USD
    convention, t up) and ``colors`` (K, 3) linear RGB with their interpolation tokens; ``holes``
    face indices to drop; ``smooth``: without normals, shade with smooth vertex normals (else
    flat)."""

    points: np.ndarray
    counts: np.ndarray
    indices: np.ndarray
    normals: np.ndarray | None = None
    normal_interp: str = UsdGeom.Tokens.vertex
    uvs: np.ndarray | None = None
    uv_interp: str = UsdGeom.Tokens.vertex
    left_handed: bool = False
    holes: np.ndarray | None = None
    colors: np.ndarray | None = None
    color_interp: str = UsdGeom.Tokens.vertex
    smooth: bool = False


@dataclass(frozen=True, eq=False)
class Triangles:
    """Triangulated mesh: per element (a unique (point, normal, uv, colour) combination)
    ``positions`` (E, 3), ``normals`` (E, 3) or None, ``uvs`` (E, 2) (Mitsuba convention),
    ``colors`` (E, 3) or None; ``tris`` (T, 3) element indices, counter-clockwise; ``tri_face``
    (T,) the polygon each triangle comes from."""

    positions: np.ndarray
    normals: np.ndarray | None
    uvs: np.ndarray
    tris: np.ndarray
    tri_face: np.ndarray
    colors: np.ndarray | None = None


def _array(value, dtype, width: int | None = None) -> np.ndarray:
    arr = np.asarray(value if value is not None else [], dtype=dtype)
    return arr.reshape(-1, width) if width else arr.reshape(-1)


def _primvar(mesh: UsdGeom.Mesh, name: str, time: Usd.TimeCode, width: int):
    primvar = UsdGeom.PrimvarsAPI(mesh).GetPrimvar(name)
    if not primvar or not primvar.HasAuthoredValue():
        return None, ""
    return _array(primvar.ComputeFlattened(time), np.float64, width), primvar.GetInterpolation()


def uv_primvar_name(mesh: UsdGeom.Mesh, preferred: str | None) -> str | None:
    """The UV primvar to use: ``preferred`` if authored, else the first of ``UV_NAMES``, else the
    first texture-coordinate typed primvar; None when the mesh has none."""
    api = UsdGeom.PrimvarsAPI(mesh)
    for name in ([preferred] if preferred else []) + list(UV_NAMES):
        if api.HasPrimvar(name) and api.GetPrimvar(name).HasAuthoredValue():
            return name
    for primvar in api.GetPrimvarsWithAuthoredValues():
        if primvar.GetTypeName() in _TEXCOORD_TYPES:
            return primvar.GetPrimvarName()
    return None


def finite(values: np.ndarray, what: str, prim) -> np.ndarray:
    """``values`` when every entry is finite; else SceneError naming the prim."""
    bad = ~np.isfinite(values)
    if bad.any():
        raise SceneError(f"{prim}: {int(bad.any(axis=-1).sum()) if values.ndim > 1 else int(bad.sum())} "
                         f"non-finite {what} (NaN or Inf); fix the asset")
    return values


def mesh_polygons(mesh: UsdGeom.Mesh, time: Usd.TimeCode, uv_name: str | None, color_name: str | None,
                  warnings: list[str], points=None) -> Polygons | None:
    """The polygons of a UsdGeom.Mesh at ``time`` (``points`` overrides its points: skinning);
    ``color_name`` the colour primvar the slot reads, if any. None (with a warning) when
    malformed; SceneError for non-finite points or normals."""
    path = mesh.GetPath()
    points = finite(_array(mesh.GetPointsAttr().Get(time) if points is None else points, np.float64, 3),
                    "points", f"mesh {path}")
    counts = _array(mesh.GetFaceVertexCountsAttr().Get(time), np.int64)
    indices = _array(mesh.GetFaceVertexIndicesAttr().Get(time), np.int64)
    in_range = len(indices) == 0 or (indices.min() >= 0 and indices.max() < len(points))
    if counts.sum() != len(indices) or not in_range:
        warnings.append(f"mesh {path}: faceVertexCounts/faceVertexIndices do not match its "
                        f"{len(points)} points; mesh skipped")
        return None
    normals, n_interp = _primvar(mesh, "normals", time, 3)
    if normals is None:
        values = mesh.GetNormalsAttr().Get(time)
        if values is not None and len(values):
            normals, n_interp = _array(values, np.float64, 3), mesh.GetNormalsInterpolation()
    if normals is not None:
        finite(normals, "normals", f"mesh {path}")
    name = uv_primvar_name(mesh, uv_name)
    uvs, uv_interp = _primvar(mesh, name, time, 2) if name else (None, "")
    colors, c_interp = _primvar(mesh, color_name, time, 3) if color_name else (None, "")
    return Polygons(points, counts, indices, normals, n_interp, uvs, uv_interp,
                    mesh.GetOrientationAttr().Get(time) == UsdGeom.Tokens.leftHanded,
                    _array(mesh.GetHoleIndicesAttr().Get(time), np.int64), colors, c_interp or UsdGeom.Tokens.vertex)


def _is_convex(pts: np.ndarray) -> np.ndarray:
    """(n, k, 3) polygons -> (n,) True where every corner turns the same way (Newell normal)."""
    nxt = np.roll(pts, -1, axis=1)
    normal = np.cross(pts, nxt).sum(axis=1)
    turn = np.einsum("nkc,nc->nk", np.cross(nxt - pts, np.roll(pts, -2, axis=1) - nxt), normal)
    return np.all(turn >= -1e-9 * np.abs(turn).max(axis=1, keepdims=True), axis=1)


def _ear_clip(pts: np.ndarray) -> list[tuple[int, int, int]]:
    """Triangles (local corner indices, counter-clockwise about the Newell normal) of one simple
    polygon ``pts`` (k, 3)."""
    n = np.cross(pts, np.roll(pts, -1, axis=0)).sum(axis=0)
    n = n / max(float(np.linalg.norm(n)), 1e-300)
    u = np.cross(n, [1.0, 0.0, 0.0] if abs(n[0]) < 0.9 else [0.0, 1.0, 0.0])
    u = u / np.linalg.norm(u)
    p2 = np.stack([pts @ u, pts @ np.cross(n, u)], axis=1)  # (u, n x u, n) is right-handed
    remaining, out = list(range(len(pts))), []

    def cross(a, b, c) -> float:
        return float((b[0] - a[0]) * (c[1] - a[1]) - (b[1] - a[1]) * (c[0] - a[0]))

    guard = 0
    while len(remaining) > 3 and guard < len(pts) ** 2:
        guard += 1
        for j in range(len(remaining)):
            i0, i1, i2 = remaining[j - 1], remaining[j], remaining[(j + 1) % len(remaining)]
            a, b, c = p2[i0], p2[i1], p2[i2]
            if cross(a, b, c) <= 0:
                continue
            if any(cross(a, b, p2[m]) >= 0 and cross(b, c, p2[m]) >= 0 and cross(c, a, p2[m]) >= 0
                   for m in remaining if m not in (i0, i1, i2)):  # another corner inside or on it
                continue
            out.append((i0, i1, i2))
            remaining.pop(j)
            break
        else:  # degenerate polygon: fan the rest
            break
    out += [(remaining[0], remaining[k], remaining[k + 1]) for k in range(1, len(remaining) - 1)]
    return out


def _triangulate_faces(points: np.ndarray, counts: np.ndarray, indices: np.ndarray
                       ) -> tuple[np.ndarray, np.ndarray]:
    """Corner triplets (T, 3) and the face of each triangle: fans for triangles and convex faces,
    ear clipping for concave ones."""
    starts = np.concatenate([[0], np.cumsum(counts)[:-1]]).astype(np.int64)
    tris, faces = [], []
    for k in np.unique(counts[counts >= 3]):
        sel = np.flatnonzero(counts == k)
        corner = starts[sel][:, None] + np.arange(k)
        convex = np.ones(len(sel), bool) if k == 3 else _is_convex(points[indices[corner]])
        fan = np.stack([np.zeros(k - 2, np.int64), np.arange(1, k - 1), np.arange(2, k)], axis=1)
        tris.append(corner[convex][:, fan].reshape(-1, 3))
        faces.append(np.repeat(sel[convex], k - 2))
        for row, face in zip(corner[~convex], sel[~convex]):
            local = np.array(_ear_clip(points[indices[row]]), dtype=np.int64).reshape(-1, 3)
            tris.append(row[local])
            faces.append(np.full(len(local), face))
    if not tris:
        return np.zeros((0, 3), np.int64), np.zeros(0, np.int64)
    return np.concatenate(tris), np.concatenate(faces)


def _source(interp: str, counts: np.ndarray, indices: np.ndarray) -> np.ndarray:
    """Index into a primvar array for each face corner."""
    if interp == UsdGeom.Tokens.faceVarying:
        return np.arange(len(indices))
    if interp == UsdGeom.Tokens.uniform:
        return np.repeat(np.arange(len(counts)), counts)
    if interp == UsdGeom.Tokens.constant:
        return np.zeros(len(indices), dtype=np.int64)
    return indices  # vertex, varying


def _expected(interp: str, poly: Polygons) -> int:
    return {UsdGeom.Tokens.faceVarying: len(poly.indices), UsdGeom.Tokens.uniform: len(poly.counts),
            UsdGeom.Tokens.constant: 1}.get(interp, len(poly.points))


def _box_uv(positions: np.ndarray, axis: np.ndarray) -> np.ndarray:
    """World positions (E, 3) projected along their dominant ``axis`` (E,) -> (E, 2) metres."""
    pick = np.array([[2, 1], [0, 2], [0, 1]])[axis]
    return np.take_along_axis(positions, pick, axis=1)


def _fitting(values: np.ndarray | None, interp: str, poly: Polygons, label: str, name: str, fallback: str,
             warnings: list[str]) -> np.ndarray | None:
    """``values`` (the primvar ``name`` of ``poly``, interpolation ``interp``) when their count
    fits it, else None with the warning 'LABEL: N INTERP NAME, expected M; FALLBACK'."""
    if values is None or len(values) == _expected(interp, poly):
        return values
    warnings.append(f"{label}: {len(values)} {interp} {name}, expected {_expected(interp, poly)}; {fallback}")
    return None


def triangulate(poly: Polygons, world: np.ndarray, label: str,
                warnings: list[str]) -> Triangles | None:
    """Triangles of ``poly`` transformed by the 4x4 column-vector matrix ``world`` (local ->
    Mitsuba world, metres). Returns None (with a warning) when no triangle is left."""
    counts, indices = poly.counts, poly.indices
    if np.any(counts < 3):
        warnings.append(f"{label}: {int(np.sum(counts < 3))} faces with fewer than 3 vertices dropped")
    corners, tri_face = _triangulate_faces(poly.points, counts, indices)
    if poly.holes is not None and len(poly.holes):
        keep = ~np.isin(tri_face, poly.holes)
        corners, tri_face = corners[keep], tri_face[keep]
    if len(corners) == 0:
        warnings.append(f"{label}: no triangles; mesh skipped")
        return None
    linear = world[:3, :3]
    if poly.left_handed != (np.linalg.det(linear) < 0):
        corners = corners[:, [0, 2, 1]]
    points = poly.points @ linear.T + world[:3, 3]

    normals = _fitting(poly.normals, poly.normal_interp, poly, label, "normals", "normals ignored (flat shading)",
                       warnings)
    if normals is not None:
        normals = normals @ np.linalg.inv(linear)
        length = np.linalg.norm(normals, axis=1, keepdims=True)
        if np.any(~np.isfinite(length) | (length < 1e-12)):
            warnings.append(f"{label}: zero or non-finite normals; normals ignored (flat shading)")
            normals = None
        else:
            normals = normals / length
    uvs = _fitting(poly.uvs, poly.uv_interp, poly, label, "UVs", "box-projected UVs used", warnings)
    colors = _fitting(poly.colors, poly.color_interp, poly, label, "colours", "the slot's fallback colour used",
                      warnings)
    point_of = indices[corners]  # (T, 3)
    if normals is None and poly.smooth:
        normals, n_of = _vertex_normals(points, point_of), point_of
    else:
        n_of = (_source(poly.normal_interp, counts, indices)[corners] if normals is not None
                else np.zeros_like(corners))
    if uvs is not None:
        uv_of = _source(poly.uv_interp, counts, indices)[corners]
    else:
        p = points[point_of]
        face_n = np.cross(p[:, 1] - p[:, 0], p[:, 2] - p[:, 0])
        uv_of = np.repeat(np.argmax(np.abs(face_n), axis=1)[:, None], 3, axis=1)
    c_of = _source(poly.color_interp, counts, indices)[corners] if colors is not None else np.zeros_like(corners)
    unique, inverse = _unique_rows([point_of.ravel(), n_of.ravel(), uv_of.ravel(), c_of.ravel()])
    positions = points[unique[:, 0]]
    if uvs is not None:
        uv = uvs[unique[:, 2]] * [1.0, -1.0] + [0.0, 1.0]
    else:
        uv = _box_uv(positions, unique[:, 2]) * [1.0, -1.0] + [0.0, 1.0]
    return Triangles(positions, None if normals is None else normals[unique[:, 1]], uv,
                     inverse.reshape(-1, 3), tri_face, None if colors is None else colors[unique[:, 3]])


def _vertex_normals(points: np.ndarray, tris: np.ndarray) -> np.ndarray:
    """(P, 3) area-weighted unit vertex normals of triangles ``tris`` (T, 3) over ``points``."""
    p = points[tris]
    face = np.cross(p[:, 1] - p[:, 0], p[:, 2] - p[:, 0])
    acc = np.zeros_like(points)
    for k in range(3):
        np.add.at(acc, tris[:, k], face)
    length = np.linalg.norm(acc, axis=1, keepdims=True)
    return np.where(length > 1e-30, acc / np.maximum(length, 1e-30), [0.0, 0.0, 1.0])


def _unique_rows(columns: list[np.ndarray]) -> tuple[np.ndarray, np.ndarray]:
    """(unique rows (U, K), inverse (N,)) of the non-negative integer columns (N,) each, through
    one packed int64 key when the value ranges allow (much less memory than rows)."""
    sizes = [int(c.max()) + 1 if len(c) else 1 for c in columns]
    if float(np.prod([float(n) for n in sizes])) < 2.0 ** 62:
        key = np.zeros(len(columns[0]), dtype=np.int64)
        for column, size in zip(columns, sizes):
            key = key * size + column
        packed, inverse = np.unique(key, return_inverse=True)
        rows = np.empty((len(packed), len(columns)), dtype=np.int64)
        for k in range(len(columns) - 1, -1, -1):
            packed, rows[:, k] = np.divmod(packed, sizes[k])
        return rows, inverse.reshape(-1)
    unique, inverse = np.unique(np.stack(columns, axis=1), axis=0, return_inverse=True)
    return unique, inverse.reshape(-1)


def split_by_slot(tri: Triangles, face_slot: np.ndarray, slots: list[str]) -> list[MeshData]:
    """One compact ``MeshData`` per slot used: ``face_slot`` (F,) indexes ``slots`` per face."""
    out = []
    tri_slot = face_slot[tri.tri_face]
    for i, slot in enumerate(slots):
        sel = tri.tris[tri_slot == i]
        if len(sel) == 0:
            continue
        used, inverse = np.unique(sel.ravel(), return_inverse=True)
        normals = None if tri.normals is None else tri.normals[used].astype(np.float32)
        colors = None if tri.colors is None else tri.colors[used].astype(np.float32)
        out.append(MeshData(slot, tri.positions[used].astype(np.float32),
                            inverse.reshape(-1, 3).astype(np.uint32), normals,
                            tri.uvs[used].astype(np.float32), colors))
    return out
