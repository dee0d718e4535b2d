"""Catmull-Clark and Loop refinement: known vertex rules, boundaries and corners, primvars,
GeomSubsets kept on the refined faces and the face budget."""
from __future__ import annotations

import numpy as np
import pytest
from pxr import UsdGeom, UsdShade

from pipeline.scenes.converted import MeshData
from pipeline.scenes.subdivision import refine
from pipeline.scenes.usd import convert_stage
from pipeline.scenes.usd_mesh import Polygons
from schemas.spec import StageOptions
from tests.scenes.stage_builders import add_material, add_mesh, new_stage

CUBE = Polygons(np.array([(x, y, z) for x in (-1, 1) for y in (-1, 1) for z in (-1, 1)], float), np.full(6, 4),
                np.array([0, 1, 3, 2, 4, 6, 7, 5, 0, 4, 5, 1, 2, 3, 7, 6, 0, 2, 6, 4, 1, 5, 7, 3]))


def test_catmull_clark_cube_follows_the_vertex_rule_and_tends_to_a_sphere():
    once, parent = refine(CUBE, UsdGeom.Tokens.catmullClark, 1)
    assert len(once.counts) == 24 and len(once.points) == 26 and once.smooth
    np.testing.assert_allclose(np.abs(once.points[:8]), 5.0 / 9.0)  # (Q + 2R + (n - 3)S) / n, n = 3
    assert np.bincount(parent).tolist() == [4] * 6
    radius = np.linalg.norm(refine(CUBE, UsdGeom.Tokens.catmullClark, 3)[0].points, axis=1)
    assert radius.max() / radius.min() < 1.1


def test_open_surfaces_keep_corners_and_boundaries():
    quad = Polygons(np.array([(0, 0, 0), (1, 0, 0), (1, 1, 0), (0, 1, 0)], float), np.array([4]),
                    np.arange(4), uvs=np.array([(0, 0), (1, 0), (1, 1), (0, 1)], float))
    out, _ = refine(quad, UsdGeom.Tokens.catmullClark, 2)
    np.testing.assert_allclose(out.points[:4], quad.points)  # corners (one face) stay put
    assert np.allclose(out.points[:, 2], 0.0) and len(out.uvs) == 4 * len(out.counts)
    tri = Polygons(np.array([(0, 0, 0), (1, 0, 0), (0, 1, 0)], float), np.array([3]), np.arange(3))
    loop, _ = refine(tri, UsdGeom.Tokens.loop, 1)
    assert len(loop.counts) == 4 and set(loop.counts) == {3}
    assert {tuple(p) for p in loop.points[3:]} == {(0.5, 0.0, 0.0), (0.0, 0.5, 0.0), (0.5, 0.5, 0.0)}


def test_subsets_survive_refinement_and_the_face_budget_lowers_the_level():
    stage = new_stage()
    mesh = add_mesh(stage, "/World/Strip", [(0, 0, 0), (1, 0, 0), (2, 0, 0), (0, 1, 0), (1, 1, 0), (2, 1, 0)],
                    [4, 4], [0, 1, 4, 3, 1, 2, 5, 4])
    mesh.CreateSubdivisionSchemeAttr(UsdGeom.Tokens.catmullClark)
    red, blue = add_material(stage, "red"), add_material(stage, "blue")
    for name, faces, material in (("left", [0], red), ("right", [1], blue)):
        subset = UsdShade.MaterialBindingAPI(mesh.GetPrim()).CreateMaterialBindSubset(name, faces)
        UsdShade.MaterialBindingAPI.Apply(subset.GetPrim()).Bind(material)
    conv = convert_stage(stage, StageOptions(subdivision_level=2))
    parts = {v.slot: v for v in conv.scene_dict.values() if isinstance(v, MeshData)}
    assert {s: len(p.faces) for s, p in parts.items()} == {"red": 32, "blue": 32}  # 16 quads each
    assert parts["red"].positions[:, 0].max() <= 1.0 + 1e-6 <= parts["blue"].positions[:, 0].max() + 1e-6
    lowered = convert_stage(stage, StageOptions(subdivision_level=3, subdivision_max_faces=40))
    assert sum(len(v.faces) for v in lowered.scene_dict.values() if isinstance(v, MeshData)) == 64
    assert any("refined below level 3" in w and "/World/Strip" in w for w in lowered.warnings)
    with pytest.raises(ValueError):
        StageOptions(subdivision_level=9)
