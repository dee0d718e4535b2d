"""Peak memory of converting and previewing a large USD scene, against a bare usd-core read of
the same stage.

The scene is authored here, procedurally: a grid of meshes of quads (with normals and UVs, one
UsdPreviewSurface material per mesh, stored as .usdc) totalling ``triangles`` triangles. Each
measurement runs in a fresh process and reports its peak resident set size (ru_maxrss):
  ours       ``load_scene`` (open, convert) + ``build_scene`` + a 4-spp path-traced preview at
             128 x 128, as ``mcdp scene render`` and the dataset worker do;
  baseline   usd-core alone: open the stage, traverse it and read every mesh's points, face
             counts, indices, normals and UVs into numpy (the least any converter must read).
Rounds alternate the two; each one's median is kept. Target: ours under 2 GB.

    .venv/bin/python benchmarks/scene_memory.py [--quick]
Last stdout line: {"triangles", "ours_peak_mb", "baseline_peak_mb", "ratio", "ours_s",
"baseline_s", "under_2gb"}
"""
from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
FULL = {"triangles": 3_000_000, "meshes": 24, "rounds": 2}
QUICK = {"triangles": 400_000, "meshes": 8, "rounds": 1}
TARGET_MB = 2048.0

_AUTHOR = r"""
import sys
import numpy as np
from pxr import Sdf, Usd, UsdGeom, UsdShade, Vt
path, triangles, meshes = sys.argv[1], int(sys.argv[2]), int(sys.argv[3])
n = max(2, int(round((triangles / meshes / 2) ** 0.5)))  # n x n quads per mesh
stage = Usd.Stage.CreateNew(path)
UsdGeom.SetStageUpAxis(stage, "Y")
UsdGeom.SetStageMetersPerUnit(stage, 1.0)
UsdGeom.Xform.Define(stage, "/World")
g = np.linspace(0.0, 1.0, n + 1)
x, z = np.meshgrid(g, g)
i = np.arange(n)
a = (i[:, None] * (n + 1) + i[None, :]).ravel()
quads = np.stack([a, a + n + 1, a + n + 2, a + 1], axis=1).ravel().astype(np.int32)
side = int(np.ceil(meshes ** 0.5))
for k in range(meshes):
    y = 0.05 * np.sin(7.0 * x + k) * np.cos(5.0 * z)
    points = np.stack([x + 1.1 * (k % side), y, z + 1.1 * (k // side)], axis=-1).reshape(-1, 3)
    mesh = UsdGeom.Mesh.Define(stage, f"/World/Tile{k}")
    mesh.CreatePointsAttr(Vt.Vec3fArray.FromNumpy(points.astype(np.float32)))
    mesh.CreateFaceVertexCountsAttr(Vt.IntArray.FromNumpy(np.full(n * n, 4, np.int32)))
    mesh.CreateFaceVertexIndicesAttr(Vt.IntArray.FromNumpy(quads))
    mesh.CreateNormalsAttr(Vt.Vec3fArray.FromNumpy(np.tile(np.float32([0, 1, 0]), (len(points), 1))))
    mesh.SetNormalsInterpolation(UsdGeom.Tokens.vertex)
    mesh.CreateSubdivisionSchemeAttr(UsdGeom.Tokens.none)
    st = UsdGeom.PrimvarsAPI(mesh).CreatePrimvar("st", Sdf.ValueTypeNames.TexCoord2fArray, UsdGeom.Tokens.vertex)
    st.Set(Vt.Vec2fArray.FromNumpy(np.stack([x, z], axis=-1).reshape(-1, 2).astype(np.float32)))
    material = UsdShade.Material.Define(stage, f"/World/Looks/M{k}")
    shader = UsdShade.Shader.Define(stage, f"/World/Looks/M{k}/Surface")
    shader.CreateIdAttr("UsdPreviewSurface")
    shader.CreateInput("diffuseColor", Sdf.ValueTypeNames.Color3f).Set((0.2 + 0.6 * k / meshes, 0.5, 0.3))
    material.CreateSurfaceOutput().ConnectToSource(shader.ConnectableAPI(), "surface")
    UsdShade.MaterialBindingAPI.Apply(mesh.GetPrim()).Bind(material)
stage.Save()
print(meshes * n * n * 2)
"""

_OURS = r"""
import json, resource, sys, time
t0 = time.perf_counter()
import mitsuba as mi
import numpy as np
from pipeline.scenes import build_scene, load_scene
conv = load_scene(sys.argv[1])
scene = build_scene(conv, 128, 128, {"type": "path", "max_depth": 4})
image = np.array(mi.render(scene, spp=4))
assert np.isfinite(image).all()
print(json.dumps({"peak_mb": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0,
                  "seconds": time.perf_counter() - t0}))
"""

_BASELINE = r"""
import json, resource, sys, time
t0 = time.perf_counter()
import numpy as np
from pxr import Usd, UsdGeom
stage = Usd.Stage.Open(sys.argv[1], Usd.Stage.LoadAll)
arrays = []
for prim in stage.Traverse():
    if prim.IsA(UsdGeom.Mesh):
        mesh = UsdGeom.Mesh(prim)
        st = UsdGeom.PrimvarsAPI(mesh).GetPrimvar("st")
        arrays.append([np.asarray(v) for v in (mesh.GetPointsAttr().Get(), mesh.GetFaceVertexCountsAttr().Get(),
                       mesh.GetFaceVertexIndicesAttr().Get(), mesh.GetNormalsAttr().Get(), st.Get())])
print(json.dumps({"peak_mb": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0,
                  "seconds": time.perf_counter() - t0}))
"""


def _run(code: str, *args: str) -> dict:
    out = subprocess.run([sys.executable, "-c", code, *args], cwd=REPO, check=True, capture_output=True,
                         text=True, env={**os.environ, "PYTHONPATH": str(REPO)})
    return json.loads(out.stdout.strip().splitlines()[-1])


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="a smaller scene, one round")
    cfg = QUICK if parser.parse_args().quick else FULL
    with tempfile.TemporaryDirectory() as tmp:
        path = str(Path(tmp) / "tiles.usdc")
        triangles = int(subprocess.run([sys.executable, "-c", _AUTHOR, path, str(cfg["triangles"]),
                                        str(cfg["meshes"])], check=True, capture_output=True,
                                       text=True).stdout.strip())
        runs: dict[str, list[dict]] = {"ours": [], "baseline": []}
        for r in range(cfg["rounds"]):
            for mode in ("ours", "baseline") if r % 2 == 0 else ("baseline", "ours"):
                runs[mode].append(_run(_OURS if mode == "ours" else _BASELINE, path))
                print(f"round {r} {mode}: {runs[mode][-1]}", file=sys.stderr)
    med = {m: {k: statistics.median(x[k] for x in v) for k in ("peak_mb", "seconds")} for m, v in runs.items()}
    print(json.dumps({"triangles": triangles, "ours_peak_mb": round(med["ours"]["peak_mb"], 1),
                      "baseline_peak_mb": round(med["baseline"]["peak_mb"], 1),
                      "ratio": round(med["ours"]["peak_mb"] / med["baseline"]["peak_mb"], 2),
                      "ours_s": round(med["ours"]["seconds"], 2), "baseline_s": round(med["baseline"]["seconds"], 2),
                      "under_2gb": med["ours"]["peak_mb"] < TARGET_MB}))


if __name__ == "__main__":
    main()
