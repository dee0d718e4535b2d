"""UsdSkel: skinned meshes posed at the stage's time code with usd-core's own linear-blend /
dual-quaternion skinning (``UsdSkel.SkinningQuery``). Skinned points come out in skeleton space,
so the skeleton's local-to-world transform places them (the mesh's own transform is not
applied, as UsdSkel prescribes)."""
from __future__ import annotations

import numpy as np
from pxr import Usd, UsdGeom, UsdSkel, Vt

#: Prim types that only drive skinning (converted through the meshes they pose).
SKEL_TYPES = ("Skeleton", "SkelAnimation", "BlendShape")


def skinned_meshes(stage: Usd.Stage, time: Usd.TimeCode, xforms: UsdGeom.XformCache,
                   warnings: list[str]) -> dict[str, tuple[np.ndarray, np.ndarray]]:
    """Mesh prim path -> (skinned points (P, 3) in skeleton space, the skeleton's local-to-world
    Gf matrix as numpy (4, 4), row-vector convention) for every skinned mesh under a SkelRoot."""
    cache = UsdSkel.Cache()
    out: dict[str, tuple[np.ndarray, np.ndarray]] = {}
    predicate = Usd.TraverseInstanceProxies()
    it = iter(Usd.PrimRange.Stage(stage, predicate))
    for prim in it:
        if not prim.IsA(UsdSkel.Root):
            continue
        it.PruneChildren()
        root = UsdSkel.Root(prim)
        cache.Populate(root, predicate)
        for binding in cache.ComputeSkelBindings(root, predicate):
            skeleton = binding.GetSkeleton()
            transforms = cache.GetSkelQuery(skeleton).ComputeSkinningTransforms(time)
            skel_world = np.array(xforms.GetLocalToWorldTransform(skeleton.GetPrim()), dtype=float)
            for query in binding.GetSkinningTargets():
                target = query.GetPrim()
                if not target.IsA(UsdGeom.Mesh):
                    warnings.append(f"skinned {target.GetTypeName()} {target.GetPath()} is rendered in its "
                                    "rest pose (only meshes are skinned)")
                    continue
                points = Vt.Vec3fArray(UsdGeom.Mesh(target).GetPointsAttr().Get(time) or [])
                if transforms is None or not query.ComputeSkinnedPoints(transforms, points, time):
                    warnings.append(f"skinned mesh {target.GetPath()}: skinning failed; rest pose rendered")
                    continue
                out[str(target.GetPath())] = (np.asarray(points, dtype=np.float64), skel_world)
    return out
