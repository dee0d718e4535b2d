"""Ablation on pipeline-made data: kernel vs direct prediction, residual vs plain blocks, MAPE vs
MSE loss (the seed's §7.3-7.5 comparisons), each a short seeded CPU run, two seeds.

Data: runs/quickstart/dataset.zarr when present, else a small store rendered from
configs/quickstart.yaml shrunk (32 x 32, 4 training, 2 validation and 2 test items). It is a
study (``pipeline.evaluate.study.ablation``, run by ``pipeline.flows.compose.run_study`` as `mcdp
study ablation` runs it): patches from the training items (importance sampled), every
configuration changing one thing from the base (the default ``TrainingConfig``; with --quick a
smaller one, ``QUICK_BASE``), validated on the validation items and scored on the test items at
every total spp, untrimmed. Spread = half the range over the seeds.

    .venv/bin/python benchmarks/ablation.py [--quick] [--steps N]
Last stdout line: {"configs": {name: {"relmse", "ssim", "relmse_mean", ...}}, "noisy", ...}.
"""
from __future__ import annotations

import argparse
import json
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))
QUICKSTART_STORE = REPO / "runs" / "quickstart" / "dataset.zarr"
SEEDS = (0, 1)
#: --quick: a 16-channel, one-block network on batches of 8 (a quarter of the default's FLOPs).
QUICK_BASE = {"channels": 16, "blocks": 1, "batch_size": 8, "learning_rate": 3e-3}
VARIANTS: dict[str, dict] = {
    "kernel+residual+mape (base)": {},
    "direct prediction": {"reconstruction": "direct"},
    "plain blocks": {"residual": False},
    "mse loss": {"loss": "mse"},
}


def _store(tmp: str) -> str:
    """The quickstart store, or a small one rendered into ``tmp``."""
    if QUICKSTART_STORE.exists():
        return str(QUICKSTART_STORE)
    from pipeline.flows.compose import SERIAL
    from schemas.io import load

    cfg = load(REPO / "configs" / "quickstart.yaml").dataset
    cfg.render.width = cfg.render.height = 32
    cfg.render.spp_ladder = [1, 2, 4, 8]
    cfg.render.reference_spp = 256
    items = cfg.spaces[0]
    items.train_count, items.validation_count, items.test_count = 4, 2, 2
    return SERIAL.render(f"{tmp}/dataset.zarr", cfg, "item")


def _spread(values: list[float]) -> float:
    return float((max(values) - min(values)) / 2)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="short runs (< 5 minutes in all)")
    ap.add_argument("--steps", type=int, help="training steps per run (default 200 quick, 600 otherwise)")
    args = ap.parse_args()
    steps = args.steps or (200 if args.quick else 600)
    base = {"device": "cpu", "steps": steps, "checkpoint_every": 0, **(QUICK_BASE if args.quick else {})}

    from pipeline.evaluate.study import ablation
    from pipeline.flows.compose import run_study
    from pipeline.score.aggregate import mean
    from pipeline.score.loop import score
    from pipeline.score.method import Method
    from pipeline.store import DatasetStore
    from schemas.run import PatchConfig, TrainingConfig

    start = time.perf_counter()
    results: dict[str, dict] = {}
    with tempfile.TemporaryDirectory() as tmp:
        store_path = _store(tmp)
        store = DatasetStore(store_path)
        test_items = [store.read_item(i) for i in store.complete_items("test")]
        patch_cfg = PatchConfig(size=min(32, *store.attrs["resolution"]), per_item=16 if args.quick else 32)
        rows = score([Method("noisy", lambda b: b["color"])], test_items, metrics=("relmse", "ssim"))
        noisy = {m: mean(rows, m) for m in ("relmse", "ssim")}
        runs = ablation(store, TrainingConfig(**base), patch_cfg, VARIANTS, seeds=len(SEEDS))
        study = run_study(store_path, runs, f"{tmp}/study", trim=0.0, metrics=("relmse", "ssim"))
        for name in VARIANTS:
            done = [r for r in study if r.run.variant == name]
            rel, ss = ([float(np.mean([v for by in r.scores[m].values() for v in by.values()])) for r in done]
                       for m in ("relmse", "ssim"))
            results[name] = {"relmse": rel, "ssim": ss, "relmse_mean": float(np.mean(rel)),
                             "relmse_spread": _spread(rel), "ssim_mean": float(np.mean(ss)), "ssim_spread": _spread(ss)}
            print(f"  {name}: relMSE {results[name]['relmse_mean']:.4f}, SSIM {results[name]['ssim_mean']:.4f}",
                  file=sys.stderr)
    seconds = time.perf_counter() - start
    print(f"{len(test_items)} test items x {len(test_items[0].total_spps)} spp from {store_path}; "
          f"{steps} steps per run, seeds {list(SEEDS)}, {seconds:.0f} s", file=sys.stderr)
    print(f"{'configuration':<30} {'test relMSE':>18} {'test SSIM':>18}", file=sys.stderr)
    print(f"{'noisy input':<30} {noisy['relmse']:>18.4f} {noisy['ssim']:>18.4f}", file=sys.stderr)
    for name, r in results.items():
        print(f"{name:<30} {r['relmse_mean']:>10.4f} ± {r['relmse_spread']:<6.4f}"
              f"{r['ssim_mean']:>10.4f} ± {r['ssim_spread']:<6.4f}", file=sys.stderr)
    print(json.dumps({"configs": results, "noisy": noisy, "base": base, "seeds": list(SEEDS),
                      "patches": patch_cfg.model_dump(), "store": store_path, "seconds": round(seconds, 1)}))


if __name__ == "__main__":
    main()
