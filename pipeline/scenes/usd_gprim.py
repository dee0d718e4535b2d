"""Tessellation of the UsdGeom intrinsic gprims (Cube, Sphere, Cylinder, Cylinder_1, Capsule,
Capsule_1, Cone, Plane) into ``Polygons`` in prim-local units, with faceVarying normals.
Surfaces of revolution are lathed about their axis with ``SEGMENTS`` segments."""
from __future__ import annotations

import math

import numpy as np
from pxr import Usd, UsdGeom

from pipeline.scenes.usd_mesh import Polygons

SEGMENTS = 32
#: Rotations taking the canonical +Z axis (and the XY plane) to each USD axis token.
_AXIS = {"Z": np.eye(3), "X": np.array([[0.0, 0.0, 1.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]]),
         "Y": np.array([[0.0, 1.0, 0.0], [0.0, 0.0, 1.0], [1.0, 0.0, 0.0]])}
_PLANE_AXIS = {"Z": np.eye(3), "Y": np.array([[1.0, 0.0, 0.0], [0.0, 0.0, 1.0], [0.0, -1.0, 0.0]]),
               "X": np.array([[0.0, 0.0, 1.0], [0.0, 1.0, 0.0], [-1.0, 0.0, 0.0]])}
# Unit-cube corners and faces, counter-clockwise seen from outside, with their normals.
_CORNERS = np.array([(-1, -1, -1), (1, -1, -1), (1, 1, -1), (-1, 1, -1),
                     (-1, -1, 1), (1, -1, 1), (1, 1, 1), (-1, 1, 1)], dtype=float)
_FACES = [([0, 3, 2, 1], (0, 0, -1)), ([4, 5, 6, 7], (0, 0, 1)), ([0, 4, 7, 3], (-1, 0, 0)),
          ([1, 2, 6, 5], (1, 0, 0)), ([0, 1, 5, 4], (0, -1, 0)), ([3, 7, 6, 2], (0, 1, 0))]

Profile = list[tuple[float, float, float, float]]  # (radius, height, normal_r, normal_h) per point


def _lathe(polylines: list[Profile], axis: str) -> Polygons:
    """Revolve profiles about the local +Z axis (then rotate +Z onto ``axis``). Consecutive
    points of a polyline bound one band; a point of radius 0 is a pole (the band is triangles)."""
    angles = 2.0 * math.pi * np.arange(SEGMENTS + 1) / SEGMENTS
    points, counts, indices, normals = [], [], [], []

    def ring(r: float, h: float) -> list[int]:
        if r == 0.0:
            points.append((0.0, 0.0, h))
            return [len(points) - 1] * (SEGMENTS + 1)
        start = len(points)
        points.extend((r * math.cos(a), r * math.sin(a), h) for a in angles[:-1])
        return [start + j % SEGMENTS for j in range(SEGMENTS + 1)]

    def normal(nr: float, nh: float, angle: float) -> tuple[float, float, float]:
        return (nr * math.cos(angle), nr * math.sin(angle), nh)

    for line in polylines:
        rings = [ring(r, h) for r, h, _, _ in line]
        for (a, b), (ra, _, nra, nha), (rb, _, nrb, nhb) in zip(zip(rings, rings[1:]), line, line[1:]):
            for j in range(SEGMENTS):
                t0, t1, mid = angles[j], angles[j + 1], 0.5 * (angles[j] + angles[j + 1])
                corners = [(a[j], nra, nha, t0 if ra else mid), (a[j + 1], nra, nha, t1),
                           (b[j + 1], nrb, nhb, t1 if rb else mid), (b[j], nrb, nhb, t0)]
                if ra == 0.0:
                    corners = [corners[0], corners[2], corners[3]]
                elif rb == 0.0:
                    corners = corners[:3]
                counts.append(len(corners))
                for idx, nr, nh, ang in corners:
                    indices.append(idx)
                    normals.append(normal(nr, nh, ang))
    rot = _AXIS[axis]
    return Polygons(np.asarray(points) @ rot.T, np.asarray(counts), np.asarray(indices),
                    np.asarray(normals) @ rot.T, UsdGeom.Tokens.faceVarying)


def _arc(radius: float, center_h: float, phi0: float, phi1: float, steps: int) -> Profile:
    """Circular profile arc from latitude ``phi0`` to ``phi1`` (radians) about height ``center_h``."""
    out = []
    for phi in np.linspace(phi0, phi1, steps + 1):
        c, s = math.cos(phi), math.sin(phi)
        out.append((0.0 if abs(c) < 1e-12 else radius * c, center_h + radius * s, c, s))
    return out


def _frustum(r_bottom: float, r_top: float, height: float, axis: str) -> Polygons:
    """Cylinder / cone frustum centred on the origin, with flat caps."""
    h0, h1 = -height / 2.0, height / 2.0
    slope = math.hypot(height, r_bottom - r_top)
    nr, nh = height / slope, (r_bottom - r_top) / slope
    lines: list[Profile] = [[(r_bottom, h0, nr, nh), (r_top, h1, nr, nh)]]
    if r_bottom > 0:
        lines.append([(0.0, h0, 0.0, -1.0), (r_bottom, h0, 0.0, -1.0)])
    if r_top > 0:
        lines.append([(r_top, h1, 0.0, 1.0), (0.0, h1, 0.0, 1.0)])
    return _lathe(lines, axis)


def _capsule(r_bottom: float, r_top: float, height: float, axis: str) -> Polygons:
    """Capsule: a frustum of ``height`` between hemispheres of the end radii."""
    quarter = SEGMENTS // 4
    profile = (_arc(r_bottom, -height / 2.0, -math.pi / 2, 0.0, quarter)
               + _arc(r_top, height / 2.0, 0.0, math.pi / 2, quarter))
    return _lathe([profile], axis)


def _cube(size: float) -> Polygons:
    indices = np.array([i for face, _ in _FACES for i in face])
    normals = np.array([n for _, n in _FACES], dtype=float)
    return Polygons(_CORNERS * size / 2.0, np.full(6, 4), indices, normals, UsdGeom.Tokens.uniform)


def _plane(width: float, length: float, axis: str) -> Polygons:
    quad = np.array([(-width / 2, -length / 2, 0.0), (width / 2, -length / 2, 0.0),
                     (width / 2, length / 2, 0.0), (-width / 2, length / 2, 0.0)])
    rot = _PLANE_AXIS[axis]
    return Polygons(quad @ rot.T, np.array([4]), np.arange(4), np.array([[0.0, 0.0, 1.0]]) @ rot.T,
                    UsdGeom.Tokens.constant)


def gprim_polygons(prim: Usd.Prim, time: Usd.TimeCode) -> Polygons:
    """Tessellation of a gprim of a type in ``GPRIM_TYPES``."""
    kind = prim.GetTypeName()

    def get(name: str):
        return prim.GetAttribute(name).Get(time)

    if kind == "Cube":
        return _cube(float(get("size")))
    if kind == "Sphere":
        return _lathe([_arc(float(get("radius")), 0.0, -math.pi / 2, math.pi / 2, SEGMENTS // 2)], "Z")
    if kind == "Plane":
        return _plane(float(get("width")), float(get("length")), str(get("axis")))
    axis, height = str(get("axis")), float(get("height"))
    if kind in ("Cylinder_1", "Capsule_1"):
        r0, r1 = float(get("radiusBottom")), float(get("radiusTop"))
    else:
        r0 = r1 = float(get("radius"))
    if kind == "Cone":
        return _frustum(r0, 0.0, height, axis)
    if kind.startswith("Capsule"):
        return _capsule(r0, r1, height, axis)
    return _frustum(r0, r1, height, axis)


GPRIM_TYPES = ("Cube", "Sphere", "Cylinder", "Cylinder_1", "Capsule", "Capsule_1", "Cone", "Plane")
