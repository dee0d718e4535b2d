"""Pipeline render throughput vs bare `mi.render` with Mitsuba's plain `path` integrator.

Ours: `render_item` as the generate-dataset flow runs it with its default one render process
(one item after another, pruning included): both half buffers over the spp ladder, all features
with their variances, written to a fresh zarr store each round. Baseline: one `mi.render` per
item of the halves' total spp with `path`, same scene, perturbations (the ones ours accepted),
resolution, max depth and variant, converted to numpy. Ours also traces each item's path-traced
reference at the minimum reference_spp (2), and those camera samples count in ours. Rounds
alternate ours/baseline; medians are reported. Samples = camera samples traced.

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
    ap.add_argument("--quick", action="store_true", help="fewer items and rounds")
    ap.add_argument("--size", type=int, default=128, help="image side in pixels")
    args = ap.parse_args()

    from pipeline.core.variant import select_variant

    variant = select_variant()
    import mitsuba as mi

    from pipeline.dataset import PlannedItem, open_store
    from pipeline.dataset.build import render_item
    from pipeline.scenes import apply_perturbation, build_scene, load_scene
    from schemas.io import load
    from schemas.perturbation import Perturbation
    from schemas.render import ReferenceSettings

    cfg = load(Path(__file__).resolve().parents[1] / "configs" / "quickstart.yaml").dataset
    cfg.render.width = cfg.render.height = args.size
    cfg.render.reference_spp = 2
    cfg.render.reference = ReferenceSettings(kind="path_traced", rel_mse_threshold=None)
    items, rounds = (4, 3) if args.quick else (8, 5)
    entry = cfg.spaces[0]
    entry.train_count, entry.validation_count, entry.test_count = items, 0, 0
    spp_total = 2 * cfg.render.spp_ladder[-1]
    base_samples = items * spp_total * args.size * args.size
    ours_samples = items * (spp_total + cfg.render.reference_spp) * args.size * args.size

    base_scene = build_scene(load_scene(entry.space.scene), args.size, args.size,
                             {"type": "path", "max_depth": cfg.render.max_depth})
    planned = [PlannedItem(i, "train", 0, i) for i in range(items)]

    def ours_round(tmp: str, r: int) -> tuple[float, list[Perturbation]]:
        path = open_store(f"{tmp}/round{r}.zarr", cfg).path
        t = time.perf_counter()
        attrs = [render_item(path, cfg, item) for item in planned]
        return time.perf_counter() - t, [Perturbation.model_validate(a["perturbation"]) for a in attrs]

    def baseline_round(perts: list[Perturbation]) -> float:
        t = time.perf_counter()
        for i, p in enumerate(perts):
            apply_perturbation(base_scene, p)
            mi.render(base_scene, spp=spp_total, seed=i).numpy()
        return time.perf_counter() - t

    with tempfile.TemporaryDirectory() as tmp:
        _, perts = ours_round(tmp, rounds)  # warm-up: kernels compiled and cached
        baseline_round(perts)
        ours_t, base_t = [], []
        for r in range(rounds):
            base_t.append(baseline_round(perts))
            ours_t.append(ours_round(tmp, r)[0])
    ours = ours_samples / statistics.median(ours_t) / 1e6
    base = base_samples / statistics.median(base_t) / 1e6
    print(f"variant {variant}, {args.size}x{args.size}, {spp_total} spp/item (halves {cfg.render.spp_ladder}) "
          f"+ {cfg.render.reference_spp} reference spp (ours), "
          f"{items} items x {rounds} rounds", file=sys.stderr)
    print(f"ours     {ours:.3f} Msamples/s  (median round {statistics.median(ours_t):.3f} s)", file=sys.stderr)
    print(f"baseline {base:.3f} Msamples/s  (median round {statistics.median(base_t):.3f} s)", file=sys.stderr)
    print(json.dumps({"ratio": round(ours / base, 3), "ours_msamples_s": round(ours, 3),
                      "baseline_msamples_s": round(base, 3), "ours_s": round(statistics.median(ours_t), 4),
                      "baseline_s": round(statistics.median(base_t), 4), "variant": variant,
                      "size": args.size, "spp": spp_total, "items": items, "rounds": rounds}))


if __name__ == "__main__":
    main()
