"""What a training item's reference costs and how close it is to the truth: NFOR-style references
(the default for training items) against the 1024-spp path-traced reference every item had
before, each measured against a 16384-spp render of the same item.

Items: the config's spaces round-robin (item k of space k mod S), pruned as a dataset prunes
them, at the config's resolution (or --size). Per item, on the same scene:
  ladder      the item's inputs: both halves over the config's spp ladder;
  nfor-Fx     NFOR of two fresh halves of F x the top rung each (``nfor_spp_factor`` F: total
              F x the top rung's full spp), F = 1, 2 (the default), 4 and 8 (--quick: 1, 2, 4);
  path-1024   a 1024-spp path-traced reference (the old default for every item);
  truth       16384 spp path traced as two independent halves of 8192; its own error is
              estimated from the halves' difference ((A - B)^2 / 4 per pixel, relative) and
              reported as ``truth_floor``: each reference's figure is its relMSE against the
              truth minus that floor (both errors are independent, so they add).
Reference share = reference seconds / (reference + ladder seconds). relMSE as the evaluation's
(d^2 / (y^2 + 0.01), mean over pixels and channels), averaged over items (so the noisiest scenes
weigh most); ``item_ratio_geomean`` is the geometric mean over items of each item's ratio.

    .venv/bin/python benchmarks/references.py [--quick] [--config configs/library.yaml]
The first item is rendered once before timing (kernel compilation).
Last stdout line: {"nfor_share", "nfor_relmse_over_path1024" (F = 2), "factors": {F: {"share",
"relmse_over_path1024"}}, "path1024_share", "truth_floor", ...}
"""
from __future__ import annotations

import argparse
import json
import statistics
import sys
import time
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))
TRUTH_SPP = 16384
OLD_SPP = 1024


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="2 items at 48x48 instead of 5 at the config's size")
    ap.add_argument("--config", default=str(REPO / "configs" / "quickstart.yaml"), help="run config (YAML)")
    ap.add_argument("--size", type=int, default=None, help="image side in pixels (default: the config's)")
    ap.add_argument("--items", type=int, default=None, help="items (default 2 quick, 5 full)")
    args = ap.parse_args()

    from pipeline.core.variant import select_variant

    variant = select_variant()
    from pipeline.core.threads import apply_threads
    from pipeline.perturb.sampling import render_seeds
    from pipeline.references.adaptive import estimate_rel_mse
    from pipeline.references.nfor_style import nfor_reference
    from pipeline.render.ladder import render_ladder, render_reference
    from pipeline.render.pruning import sample_valid_perturbation
    from pipeline.render.scene import render_scene
    from pipeline.score.metrics import relmse
    from schemas.io import load

    apply_threads()
    cfg = load(Path(args.config)).dataset
    size = args.size or (48 if args.quick else None)
    if size:
        cfg.render.width = cfg.render.height = size
    n_items = args.items or (2 if args.quick else 5)
    ladder = list(cfg.render.spp_ladder)
    top = ladder[-1]
    factors = [1, 2, 4] if args.quick else [1, 2, 4, 8]
    rows = []
    for k in range(-1, n_items):  # item -1: the first item again, untimed (kernel compilation)
        space = cfg.spaces[max(k, 0) % len(cfg.spaces)].space
        local = max(k, 0) // len(cfg.spaces)
        scene = render_scene(space, cfg.render).scene
        sample_valid_perturbation(space, local, scene)
        s_ladder, s_ref, s_old, s_a, s_b = render_seeds(space.seed, local, 5)
        t = time.perf_counter()
        render_ladder(scene, ladder, s_ladder)
        ladder_s = time.perf_counter() - t
        refs = {f"nfor-{f}x": nfor_reference(scene, f * top, s_ref) for f in factors}
        if k < 0:
            continue
        images = {name: r.image for name, r in refs.items()}
        seconds = {name: r.seconds for name, r in refs.items()}
        images["path-1024"], _, seconds["path-1024"] = render_reference(scene, OLD_SPP, s_old)
        a, _, _ = render_reference(scene, TRUTH_SPP // 2, s_a)
        b, _, _ = render_reference(scene, TRUTH_SPP // 2, s_b)
        truth = 0.5 * (a + b)
        floor = estimate_rel_mse(a, b)
        row = {"scene": space.scene, "item": local, "ladder_s": ladder_s, "truth_floor": floor}
        for name in images:
            row[name] = {"rel_mse": relmse(images[name], truth) - floor, "seconds": seconds[name],
                         "share": seconds[name] / (seconds[name] + ladder_s)}
        rows.append(row)
        print(f"{space.scene:17s} #{local} ladder {ladder_s:5.2f}s " + " ".join(
            f"{n} {row[n]['rel_mse']:.2e} ({100 * row[n]['share']:.0f}%)" for n in images)
            + f" floor {floor:.1e}", file=sys.stderr)

    def mean(name: str, key: str) -> float:
        return statistics.fmean(r[name][key] for r in rows)

    def geomean_ratio(name: str) -> float:
        """Geometric mean over items of the item's relMSE / its path-1024 relMSE (items where
        either is within the truth's noise, <= 0, are left out)."""
        logs = [np.log(r[name]["rel_mse"] / r["path-1024"]["rel_mse"]) for r in rows
                if r[name]["rel_mse"] > 0 and r["path-1024"]["rel_mse"] > 0]
        return float(np.exp(np.mean(logs))) if logs else float("nan")

    old = mean("path-1024", "rel_mse")
    print(f"variant {variant}, {cfg.render.width}x{cfg.render.height}, ladder {ladder} per half, "
          f"{n_items} items; relMSE against {TRUTH_SPP} spp less its floor", file=sys.stderr)
    by_factor = {str(f): {"share": round(mean(f"nfor-{f}x", "share"), 3),
                          "relmse_over_path1024": round(mean(f"nfor-{f}x", "rel_mse") / old, 3),
                          "item_ratio_geomean": round(geomean_ratio(f"nfor-{f}x"), 3),
                          "rel_mse": round(mean(f"nfor-{f}x", "rel_mse"), 6)} for f in factors}
    for f, v in by_factor.items():
        print(f"nfor x{f}: share {v['share']:.2f}, relMSE {v['rel_mse']:.2e} = {v['relmse_over_path1024']:.2f}x "
              f"path-1024's (per item, geometric mean: {v['item_ratio_geomean']:.2f}x)", file=sys.stderr)
    print(f"path-1024: share {mean('path-1024', 'share'):.2f}, relMSE {old:.2e}", file=sys.stderr)
    print(json.dumps({
        "nfor_share": by_factor["2"]["share"], "nfor_relmse_over_path1024": by_factor["2"]["relmse_over_path1024"],
        "path1024_share": round(mean("path-1024", "share"), 3), "path1024_rel_mse": round(old, 6),
        "truth_floor": round(statistics.fmean(r["truth_floor"] for r in rows), 7), "factors": by_factor,
        "items": n_items, "size": cfg.render.width, "ladder": ladder, "variant": variant}))

if __name__ == "__main__":
    main()
