"""Pipeline render throughput vs bare `mi.render` with Mitsuba's plain `path` integrator.

Ours: per item, both half buffers over the spp ladder (one seeded pass per rung), all features
and their variances, and the store write. Baseline: one `mi.render` of the same total spp per
item with `path`, same scene, resolution, max depth and variant. Samples/s counts camera samples.

    .venv/bin/python benchmarks/render_throughput.py [--quick]
Last stdout line: {"ratio", "ours_msamples_s", "baseline_msamples_s", "variant", ...}
"""
from __future__ import annotations

import argparse
import json
import statistics
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="fewer items and repeats")
    ap.add_argument("--size", type=int, default=128, help="image side in pixels")
    args = ap.parse_args()

    from pipeline.render.variant import select_variant

    variant = select_variant()
    import mitsuba as mi

    from pipeline.dataset.build import render_item
    from pipeline.dataset import open_store
    from pipeline.perturb import sample_perturbation
    from pipeline.scenes import apply_perturbation, build_scene, load_scene
    from schemas.io import load

    cfg = load(Path(__file__).resolve().parents[1] / "configs" / "quickstart.yaml").dataset
    cfg.render.width = cfg.render.height = args.size
    cfg.render.reference_spp = 2  # reference excluded from the comparison: time the ladder only
    items = 3 if args.quick else 8
    cfg.train_count, cfg.validation_count = items, 1
    spp_total = 2 * cfg.render.spp_ladder[-1]
    px = args.size * args.size

    base_scene = build_scene(load_scene(cfg.space.scene), args.size, args.size,
                             {"type": "path", "max_depth": cfg.render.max_depth})
    ours_t, base_t = [], []
    with tempfile.TemporaryDirectory() as tmp:
        store = open_store(f"{tmp}/bench.zarr", cfg)
        for i in range(-1, items):  # item -1 warms both kernels up
            idx = max(i, 0)
            pert = sample_perturbation(cfg.space, idx)
            apply_perturbation(base_scene, pert)
            t = time.perf_counter()
            mi.render(base_scene, spp=spp_total, seed=idx).numpy()
            dt_base = time.perf_counter() - t
            t = time.perf_counter()
            render_item(store.path, cfg, idx if i >= 0 else items, "train")
            dt_ours = time.perf_counter() - t
            attrs = store.item_attrs(idx if i >= 0 else items) or {}
            dt_ours -= attrs.get("timings_s", {}).get("reference", 0.0)
            if i >= 0:
                base_t.append(dt_base)
                ours_t.append(dt_ours)
    ours = spp_total * px / statistics.median(ours_t) / 1e6
    base = spp_total * px / statistics.median(base_t) / 1e6
    print(f"variant {variant}, {args.size}x{args.size}, {spp_total} spp/item (halves {cfg.render.spp_ladder}), "
          f"{items} items", file=sys.stderr)
    print(f"ours     {ours:.3f} Msamples/s  (median {statistics.median(ours_t):.3f} s/item)", file=sys.stderr)
    print(f"baseline {base:.3f} Msamples/s  (median {statistics.median(base_t):.3f} s/item)", file=sys.stderr)
    print(json.dumps({"ratio": round(ours / base, 3), "ours_msamples_s": round(ours, 3),
                      "baseline_msamples_s": round(base, 3), "ours_s": round(statistics.median(ours_t), 4),
                      "baseline_s": round(statistics.median(base_t), 4), "variant": variant,
                      "size": args.size, "spp": spp_total, "items": items}))


if __name__ == "__main__":
    main()
