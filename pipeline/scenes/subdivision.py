"""Uniform subdivision of USD subdivision surfaces in numpy: Catmull-Clark (any polygons, quads
out) and Loop (triangles; other polygons are fanned first), ``level`` times. Boundaries follow
USD's default ``interpolateBoundary = edgeAndCorner`` (boundary edges as cubic B-spline curves,
vertices of a single face kept as corners); creases and corner sharpness are ignored. Primvars
(UVs, colours) are interpolated linearly per face corner. The result has no normals: it is
shaded with smooth vertex normals (``Polygons.smooth``), as USD ignores authored normals on
subdivision surfaces."""
from __future__ import annotations

from dataclasses import replace

import numpy as np
from pxr import UsdGeom

from pipeline.scenes.usd_mesh import Polygons

SCHEMES = (UsdGeom.Tokens.catmullClark, UsdGeom.Tokens.loop)


class _Topology:
    """Corners, edges and their incidences of a polygon mesh (faces with >= 3 corners)."""

    def __init__(self, n_points: int, counts: np.ndarray, indices: np.ndarray):
        self.n_points, self.counts, self.indices = n_points, counts, indices
        starts = np.concatenate([[0], np.cumsum(counts)[:-1]]).astype(np.int64)
        self.face = np.repeat(np.arange(len(counts)), counts)
        local = np.arange(len(indices)) - starts[self.face]
        self.next = starts[self.face] + (local + 1) % counts[self.face]
        self.prev = starts[self.face] + (local - 1) % counts[self.face]
        v0, v1 = indices, indices[self.next]
        keys = np.minimum(v0, v1) * n_points + np.maximum(v0, v1)
        unique, self.edge = np.unique(keys, return_inverse=True)
        self.ends = np.stack([unique // n_points, unique % n_points], axis=1)
        self.edge_faces = np.bincount(self.edge, minlength=len(unique))
        self.boundary = self.edge_faces == 1

    def sum_at(self, index: np.ndarray, values: np.ndarray, size: int) -> np.ndarray:
        """(size, D) sums of ``values`` (N, D) grouped by ``index`` (N,)."""
        return np.stack([np.bincount(index, values[:, d], minlength=size) for d in range(values.shape[1])], axis=1)

    def boundary_rule(self, points: np.ndarray, interior: np.ndarray, weight_self: float) -> np.ndarray:
        """Vertex points: ``interior`` (P, 3) except on boundaries, where a vertex on exactly two
        boundary edges moves to ``weight_self * v + (1 - weight_self) / 2 * (b1 + b2)`` and a
        corner (one incident face) or a non-manifold vertex stays put."""
        b_edges = self.ends[self.boundary]
        b_count = np.bincount(b_edges.ravel(), minlength=self.n_points)
        b_sum = self.sum_at(b_edges[:, 0], points[b_edges[:, 1]], self.n_points) + self.sum_at(
            b_edges[:, 1], points[b_edges[:, 0]], self.n_points)
        faces = np.bincount(self.indices, minlength=self.n_points)
        smooth_boundary = weight_self * points + (1.0 - weight_self) / 2.0 * b_sum
        out = np.where((b_count == 2)[:, None], smooth_boundary, interior)
        fixed = (b_count > 2) | ((b_count == 2) & (faces == 1))
        return np.where(fixed[:, None], points, out)


def _corner_mids(topo: _Topology, values: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Per corner: its value, the value half-way to the next corner and half-way from the previous."""
    return values, 0.5 * (values + values[topo.next]), 0.5 * (values[topo.prev] + values)


def _catmull_clark(points: np.ndarray, topo: _Topology, corner_data: list[np.ndarray]):
    n_p, n_e, n_f = len(points), len(topo.ends), len(topo.counts)
    face_pts = topo.sum_at(topo.face, points[topo.indices], n_f) / topo.counts[:, None]
    mid = 0.5 * (points[topo.ends[:, 0]] + points[topo.ends[:, 1]])
    face_avg = topo.sum_at(topo.edge, face_pts[topo.face], n_e) / topo.edge_faces[:, None]
    edge_pts = np.where(topo.boundary[:, None], mid, 0.5 * (mid + face_avg))
    n_faces = np.maximum(np.bincount(topo.indices, minlength=n_p), 1)[:, None]
    q = topo.sum_at(topo.indices, face_pts[topo.face], n_p) / n_faces
    valence = np.maximum(np.bincount(topo.ends.ravel(), minlength=n_p), 1)[:, None]
    r = (topo.sum_at(topo.ends[:, 0], mid, n_p) + topo.sum_at(topo.ends[:, 1], mid, n_p)) / valence
    interior = (q + 2.0 * r + (valence - 3.0) * points) / valence
    vertex_pts = topo.boundary_rule(points, interior, 0.75)
    new_points = np.concatenate([vertex_pts, edge_pts, face_pts])
    quads = np.stack([topo.indices, n_p + topo.edge, np.full_like(topo.indices, n_p + n_e) + topo.face,
                      n_p + topo.edge[topo.prev]], axis=1)
    new_data = []
    for values in corner_data:
        face_mean = topo.sum_at(topo.face, values, n_f) / topo.counts[:, None]
        own, to_next, from_prev = _corner_mids(topo, values)
        new_data.append(np.stack([own, to_next, face_mean[topo.face], from_prev], axis=1).reshape(-1, values.shape[1]))
    return new_points, np.full(len(quads), 4), quads.ravel(), topo.face, new_data


def _loop(points: np.ndarray, topo: _Topology, corner_data: list[np.ndarray]):
    n_p, n_e = len(points), len(topo.ends)
    opposite = topo.sum_at(topo.edge, points[topo.indices[topo.prev]], n_e)
    ends_sum = points[topo.ends[:, 0]] + points[topo.ends[:, 1]]
    edge_pts = np.where(topo.boundary[:, None], 0.5 * ends_sum, 0.375 * ends_sum + 0.125 * opposite)
    valence = np.maximum(np.bincount(topo.ends.ravel(), minlength=n_p), 1)
    neighbours = (topo.sum_at(topo.ends[:, 0], points[topo.ends[:, 1]], n_p)
                  + topo.sum_at(topo.ends[:, 1], points[topo.ends[:, 0]], n_p))
    beta = (0.625 - (0.375 + 0.25 * np.cos(2.0 * np.pi / valence)) ** 2) / valence
    interior = (1.0 - valence * beta)[:, None] * points + beta[:, None] * neighbours
    vertex_pts = topo.boundary_rule(points, interior, 0.75)
    new_points = np.concatenate([vertex_pts, edge_pts])
    c = np.arange(0, len(topo.indices), 3)  # first corner of each triangle
    v = topo.indices[np.stack([c, c + 1, c + 2], axis=1)]
    e = n_p + topo.edge[np.stack([c, c + 1, c + 2], axis=1)]  # e[:, k]: edge from corner k to k + 1
    tris = np.stack([np.stack([v[:, 0], e[:, 0], e[:, 2]], 1), np.stack([v[:, 1], e[:, 1], e[:, 0]], 1),
                     np.stack([v[:, 2], e[:, 2], e[:, 1]], 1), np.stack([e[:, 0], e[:, 1], e[:, 2]], 1)], axis=1)
    new_data = []
    for values in corner_data:
        own, to_next, _ = _corner_mids(topo, values)
        o, m = own.reshape(-1, 3, values.shape[1]), to_next.reshape(-1, 3, values.shape[1])
        new_data.append(np.stack([o[:, 0], m[:, 0], m[:, 2], o[:, 1], m[:, 1], m[:, 0],
                                  o[:, 2], m[:, 2], m[:, 1], m[:, 0], m[:, 1], m[:, 2]], axis=1)
                        .reshape(-1, values.shape[1]))
    return new_points, np.full(4 * len(c), 3), tris.reshape(-1), np.repeat(np.arange(len(c)), 4), new_data


def _fan(counts: np.ndarray, indices: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Corner index triplets (T, 3) fanning each face, and the face of each triangle."""
    starts = np.concatenate([[0], np.cumsum(counts)[:-1]]).astype(np.int64)
    face = np.repeat(np.arange(len(counts)), np.maximum(counts - 2, 0))
    k = np.arange(len(face)) - np.repeat(np.cumsum(np.maximum(counts - 2, 0)) - np.maximum(counts - 2, 0),
                                         np.maximum(counts - 2, 0))
    first = starts[face]
    return np.stack([first, first + k + 1, first + k + 2], axis=1), face


def _as_corners(values: np.ndarray | None, interp: str, poly: Polygons) -> np.ndarray | None:
    """A primvar as one value per face corner (None stays None)."""
    if values is None:
        return None
    if interp == UsdGeom.Tokens.faceVarying:
        return values
    if interp == UsdGeom.Tokens.uniform:
        return values[np.repeat(np.arange(len(poly.counts)), poly.counts)]
    if interp == UsdGeom.Tokens.constant:
        return np.repeat(values[:1], len(poly.indices), axis=0)
    return values[poly.indices]


def refine(poly: Polygons, scheme: str, level: int) -> tuple[Polygons, np.ndarray]:
    """``poly`` subdivided ``level`` times with ``scheme`` (one of ``SCHEMES``), and the original
    face of each new face (for GeomSubsets). Faces with fewer than 3 corners are dropped first;
    holes stay holes."""
    keep = poly.counts >= 3
    corner_keep = np.repeat(keep, poly.counts)
    data = {name: _as_corners(values, interp, poly) for name, values, interp in (
        ("uvs", poly.uvs, poly.uv_interp), ("colors", poly.colors, poly.color_interp))}
    data = {name: values[corner_keep] for name, values in data.items() if values is not None}
    parent = np.flatnonzero(keep)
    points, counts, indices = poly.points, poly.counts[keep], poly.indices[corner_keep]
    if scheme == UsdGeom.Tokens.loop and np.any(counts != 3):
        tri, face = _fan(counts, indices)
        indices, counts, parent = indices[tri].ravel(), np.full(len(tri), 3), parent[face]
        data = {name: values[tri].reshape(-1, values.shape[1]) for name, values in data.items()}
    step = _loop if scheme == UsdGeom.Tokens.loop else _catmull_clark
    for _ in range(level):
        topo = _Topology(len(points), counts, indices)
        points, counts, indices, face, refined = step(points, topo, list(data.values()))
        parent = parent[face]
        data = dict(zip(data, refined))
    holes = None if poly.holes is None else np.flatnonzero(np.isin(parent, poly.holes))
    out = replace(poly, points=points, counts=counts, indices=indices, normals=None, smooth=True, holes=holes,
                  uvs=data.get("uvs"), uv_interp=UsdGeom.Tokens.faceVarying,
                  colors=data.get("colors"), color_interp=UsdGeom.Tokens.faceVarying)
    return out, parent


def refined_faces(poly: Polygons, scheme: str, level: int) -> int:
    """Faces ``refine`` would produce (without refining)."""
    counts = poly.counts[poly.counts >= 3]
    if scheme == UsdGeom.Tokens.loop:
        return int(np.maximum(counts - 2, 0).sum()) * 4 ** level
    return int(counts.sum()) * 4 ** (level - 1) if level else len(counts)
