"""Ablation on pipeline-made data: kernel vs direct prediction, residual vs plain blocks, MAPE vs
MSE loss (the seed's §7.3-7.5 comparisons), each a short seeded CPU run, two seeds.

Data: runs/quickstart/dataset.zarr when present, else a small store rendered from
configs/quickstart.yaml shrunk (32 x 32, 4 training and 2 validation items). Patches come from the
training items (default ``PatchConfig``, importance sampled); every configuration changes one
thing from the base (the default ``TrainingConfig``; with --quick a smaller one, ``QUICK_BASE``)
and is scored on the validation items at every total spp (``pipeline.train.validate``).
Spread = half the range over the seeds.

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
    from pipeline.dataset import build_dataset
    from schemas.io import load

    cfg = load(REPO / "configs" / "quickstart.yaml").dataset
    cfg.render.width = cfg.render.height = 32
    cfg.render.spp_ladder = [1, 2, 4, 8]
    cfg.render.reference_spp = 256
    cfg.train_count, cfg.validation_count = 4, 2
    return build_dataset(f"{tmp}/dataset.zarr", cfg)


def _spread(values: list[float]) -> float:
    return float((max(values) - min(values)) / 2)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="short runs (< 5 minutes in all)")
    ap.add_argument("--steps", type=int, help="training steps per run (default 200 quick, 600 otherwise)")
    args = ap.parse_args()
    steps = args.steps or (200 if args.quick else 600)
    base = {"device": "cpu", "steps": steps, "checkpoint_every": 0, **(QUICK_BASE if args.quick else {})}

    from pipeline.patches.extract import extract_patches
    from pipeline.score.metrics import relmse, ssim
    from pipeline.store import DatasetStore
    from pipeline.train.loop import train
    from schemas.run import PatchConfig, TrainingConfig

    start = time.perf_counter()
    results: dict[str, dict] = {}
    with tempfile.TemporaryDirectory() as tmp:
        store_path = _store(tmp)
        store = DatasetStore(store_path)
        train_items = [store.read_item(i) for i in store.complete_items("train")]
        val_items = [store.read_item(i) for i in store.complete_items("validation")]
        side = min(train_items[0].reference.shape[:2])
        patch_cfg = PatchConfig(size=min(32, side), per_item=16 if args.quick else 32)
        patches = extract_patches(train_items, patch_cfg, f"{tmp}/patches.zarr")["path"]
        noisy = {name: float(np.mean([metric(it.buffers(s)["color"], it.reference)
                                      for it in val_items for s in it.total_spps]))
                 for name, metric in (("relmse", relmse), ("ssim", ssim))}
        for name, change in VARIANTS.items():
            runs = []
            for seed in SEEDS:
                cfg = TrainingConfig(**{**base, "seed": seed, **change})
                out = Path(tmp) / "runs" / f"{len(results)}-{seed}"
                train(patches, cfg, str(out), validation=val_items)
                runs.append(json.loads((out / "loss.json").read_text())["validations"][-1])
            rel, ss = [r["relmse"] for r in runs], [r["ssim"] for r in runs]
            results[name] = {"relmse": rel, "ssim": ss, "relmse_mean": float(np.mean(rel)),
                             "relmse_spread": _spread(rel), "ssim_mean": float(np.mean(ss)), "ssim_spread": _spread(ss)}
            print(f"  {name}: relMSE {results[name]['relmse_mean']:.4f}, SSIM {results[name]['ssim_mean']:.4f}",
                  file=sys.stderr)
    seconds = time.perf_counter() - start
    print(f"{len(val_items)} validation items x {len(val_items[0].total_spps)} spp from {store_path}; "
          f"{steps} steps per run, seeds {list(SEEDS)}, {seconds:.0f} s", file=sys.stderr)
    print(f"{'configuration':<30} {'val relMSE':>18} {'val SSIM':>18}", file=sys.stderr)
    print(f"{'noisy input':<30} {noisy['relmse']:>18.4f} {noisy['ssim']:>18.4f}", file=sys.stderr)
    for name, r in results.items():
        print(f"{name:<30} {r['relmse_mean']:>10.4f} ± {r['relmse_spread']:<6.4f}"
              f"{r['ssim_mean']:>10.4f} ± {r['ssim_spread']:<6.4f}", file=sys.stderr)
    print(json.dumps({"configs": results, "noisy": noisy, "base": base, "seeds": list(SEEDS),
                      "patches": patch_cfg.model_dump(), "store": store_path, "seconds": round(seconds, 1)}))


if __name__ == "__main__":
    main()
