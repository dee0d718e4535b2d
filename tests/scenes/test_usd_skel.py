"""Skinned meshes are posed at the time code (usd-core's skinning), not skipped."""
from __future__ import annotations

import numpy as np
from pxr import Gf, UsdSkel, Vt

from pipeline.scenes.converted import MeshData
from pipeline.scenes.usd import convert_stage
from schemas.spec import StageOptions
from tests.scenes.stage_builders import add_mesh, new_stage


def skinned_stage():
    """A SkelRoot with a two-joint skeleton; a quad bound rigidly to the second joint, whose
    animation translates it by +2 in x at time 10 (rest pose: no motion)."""
    stage = new_stage()
    stage.SetStartTimeCode(0)
    stage.SetEndTimeCode(10)
    root = UsdSkel.Root.Define(stage, "/World/Char")
    skel = UsdSkel.Skeleton.Define(stage, "/World/Char/Skel")
    skel.CreateJointsAttr(["hip", "hip/arm"])
    rest = Vt.Matrix4dArray([Gf.Matrix4d(1), Gf.Matrix4d(1)])
    skel.CreateBindTransformsAttr(rest)
    skel.CreateRestTransformsAttr(rest)
    anim = UsdSkel.Animation.Define(stage, "/World/Char/Skel/Anim")
    anim.CreateJointsAttr(["hip", "hip/arm"])
    anim.CreateRotationsAttr(Vt.QuatfArray([Gf.Quatf(1), Gf.Quatf(1)]))
    anim.CreateScalesAttr(Vt.Vec3hArray([Gf.Vec3h(1, 1, 1)] * 2))
    translations = anim.CreateTranslationsAttr()
    translations.Set(Vt.Vec3fArray([Gf.Vec3f(0), Gf.Vec3f(0)]), 0.0)
    translations.Set(Vt.Vec3fArray([Gf.Vec3f(0), Gf.Vec3f(2, 0, 0)]), 10.0)
    UsdSkel.BindingAPI.Apply(skel.GetPrim()).CreateAnimationSourceRel().SetTargets([anim.GetPath()])
    mesh = add_mesh(stage, "/World/Char/Arm", [(0, 0, 0), (1, 0, 0), (1, 1, 0), (0, 1, 0)], [4], [0, 1, 2, 3])
    binding = UsdSkel.BindingAPI.Apply(mesh.GetPrim())
    binding.CreateSkeletonRel().SetTargets([skel.GetPath()])
    binding.CreateJointIndicesPrimvar(True, 1).Set([1])
    binding.CreateJointWeightsPrimvar(True, 1).Set([1.0])
    binding.CreateGeomBindTransformAttr(Gf.Matrix4d(1))
    assert root
    return stage


def test_skinned_mesh_is_posed_at_the_time_code():
    stage = skinned_stage()
    at = {t: convert_stage(stage, StageOptions(time_code=t)) for t in (0.0, 10.0)}
    arm = {t: conv.scene_dict["World_Char_Arm"] for t, conv in at.items()}
    assert all(isinstance(m, MeshData) for m in arm.values())
    np.testing.assert_allclose(arm[0.0].positions[:, 0].min(), 0.0, atol=1e-6)
    np.testing.assert_allclose(arm[10.0].positions[:, 0].min(), 2.0, atol=1e-6)
    assert arm[10.0].normals is not None  # smooth vertex normals of the posed surface
    assert at[10.0].counts["skinned Mesh"] == 1 and not at[10.0].unsupported
