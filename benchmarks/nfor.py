"""NFOR against the noisy input and two classical baselines on the built-in living room.

One item of the quickstart perturbation space (diffuse interior), rendered once: both halves at
8/16/32/128 spp each (total 16/32/64/256) and a path-traced reference at 4096 spp (1024 with
--quick) from an independent seed. Per total spp: relMSE of the noisy mean, a Gaussian blur,
plain NL-means and NFOR, NFOR's wall seconds per megapixel (CPU, torch threads as set) and the
process's peak RSS after NFOR ran.

    .venv/bin/python benchmarks/nfor.py [--quick]
Last stdout line: {"rows": [{"spp", "noisy", "gaussian", "nlmeans", "nfor", "nfor_s_per_mpx"}, ...],
                   "size", "reference_spp", "peak_rss_mb", "torch_threads"}
"""
from __future__ import annotations

import argparse
import json
import resource
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

HALF_SPPS = [8, 16, 32, 128]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="64x64 and a 1024-spp reference")
    ap.add_argument("--size", type=int, help="image side in pixels (default 128, 64 with --quick)")
    ap.add_argument("--reference-spp", type=int, help="reference spp (default 4096, 1024 with --quick)")
    ap.add_argument("--item", type=int, default=0, help="perturbation index of the quickstart space")
    args = ap.parse_args()
    size = args.size or (64 if args.quick else 128)
    ref_spp = args.reference_spp or (1024 if args.quick else 4096)

    import torch

    from pipeline.dataset.build import _scene_for
    from pipeline.evaluate.metrics import relmse
    from pipeline.nfor import nfor
    from pipeline.nfor.baselines import gaussian_denoise, nlmeans_denoise
    from pipeline.perturb import render_seeds, sample_perturbation
    from pipeline.render.ladder import render_ladder, render_reference
    from pipeline.scenes import apply_perturbation
    from schemas.io import load

    cfg = load(Path(__file__).resolve().parents[1] / "configs" / "quickstart.yaml").dataset
    cfg.render.width = cfg.render.height = size
    scene, _ = _scene_for(cfg.space, cfg)
    apply_perturbation(scene, sample_perturbation(cfg.space, args.item))
    seed_ladder, seed_ref = render_seeds(cfg.space.seed, args.item, 2)
    ladder = render_ladder(scene, HALF_SPPS, seed_ladder)
    reference, _, ref_s = render_reference(scene, ref_spp, seed_ref)
    print(f"living room item {args.item}, {size}x{size}: ladder {ladder.seconds:.1f} s, "
          f"reference {ref_spp} spp {ref_s:.1f} s", file=sys.stderr)
    mpx = size * size / 1e6
    rows = []
    for rung, half in enumerate(HALF_SPPS):
        a, b = ({k: v[rung] for k, v in ladder.halves[h].items()} for h in ("A", "B"))
        noisy = 0.5 * (a["color"] + b["color"])
        t0 = time.perf_counter()
        out = nfor(a, b, device="cpu")
        seconds = time.perf_counter() - t0
        row = {"spp": 2 * half, "noisy": relmse(noisy, reference),
               "gaussian": relmse(gaussian_denoise(noisy, 1.0), reference),
               "nlmeans": relmse(nlmeans_denoise(noisy, 0.25 * (a["color_var"] + b["color_var"])), reference),
               "nfor": relmse(out.color, reference), "nfor_s_per_mpx": seconds / mpx}
        row = {k: (round(v, 6) if isinstance(v, float) else v) for k, v in row.items()}
        rows.append(row)
        print(f"{row['spp']:>4} spp  noisy {row['noisy']:.5f}  gaussian {row['gaussian']:.5f}  "
              f"nlmeans {row['nlmeans']:.5f}  nfor {row['nfor']:.5f} ({row['noisy'] / row['nfor']:.1f}x)  "
              f"{row['nfor_s_per_mpx']:.1f} s/Mpx  fallbacks {out.stats['solver']['fallbacks']}", file=sys.stderr)
    peak_mb = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
    print(json.dumps({"rows": rows, "size": size, "reference_spp": ref_spp, "peak_rss_mb": round(peak_mb, 1),
                      "torch_threads": torch.get_num_threads()}))


if __name__ == "__main__":
    main()
