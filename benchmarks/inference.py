"""Denoising speed of our model vs Intel OIDN on the same image, in seconds per megapixel.

The image is a validation item of runs/quickstart/dataset.zarr (else a synthetic item) at its
lowest total spp, upscaled (nearest) to --size x --size. Ours: ``Denoiser.denoise`` end to end
(sanitising, pre-processing, tiling, network) of --model, by default the shipped
``models/library-full.pt`` (else an untrained default ``TrainingConfig`` network: the speed does
not depend on the weights). OIDN: ``pyoidn.denoise(color, albedo=..., normal=..., hdr=True,
quality='high')``. Both on the CPU with the same threads; one warm-up call each, then --repeats
rounds alternating ours and OIDN, medians.

    .venv/bin/python benchmarks/inference.py [--model CKPT] [--size 512] [--repeats 3]
Last stdout line: {"ratio", "ours_s_per_mpx", "oidn_s_per_mpx", ...}; ratio = ours / OIDN.
"""
from __future__ import annotations

import argparse
import json
import statistics
import sys
import time
from collections.abc import Callable
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))
QUICKSTART_STORE = REPO / "runs" / "quickstart" / "dataset.zarr"


def _image(size: int) -> tuple[dict[str, np.ndarray], str]:
    from pipeline.store import DatasetStore

    if QUICKSTART_STORE.exists():
        store = DatasetStore(str(QUICKSTART_STORE))
        item = store.read_item((store.complete_items("validation") or store.complete_items())[0])
        source = f"{QUICKSTART_STORE} item {item.index}"
    else:
        from pipeline.store.synthetic import synthetic_item

        item, source = synthetic_item(0, height=64, width=64, ladder=[1]), "synthetic item"
    spp = item.total_spps[0]
    small = item.buffers(spp)
    h, w = small["color"].shape[:2]
    ys, xs = np.arange(size) * h // size, np.arange(size) * w // size
    return {k: np.ascontiguousarray(v[ys][:, xs]) for k, v in small.items()}, f"{source} at {spp} spp"


def _seconds(fns: list[Callable[[], object]], repeats: int) -> list[float]:
    """Median seconds of each of ``fns``, timed in alternating rounds after one warm-up each."""
    for fn in fns:
        fn()
    times: list[list[float]] = [[] for _ in fns]
    for _ in range(repeats):
        for fn, ts in zip(fns, times):
            t = time.perf_counter()
            fn()
            ts.append(time.perf_counter() - t)
    return [statistics.median(ts) for ts in times]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--model", help="checkpoint (default: models/library-full.pt, else an untrained default network)")
    ap.add_argument("--size", type=int, default=512, help="image side in pixels")
    ap.add_argument("--repeats", type=int, default=3)
    args = ap.parse_args()

    import pyoidn
    import torch

    from pipeline.train.checkpoint import Denoiser, load_denoiser
    from pipeline.train.model import DenoisingNet
    from pipeline.train.shipped import shipped_model
    from schemas.run import TrainingConfig

    buffers, source = _image(args.size)
    if args.model is None and shipped_model("full").is_file():
        args.model = str(shipped_model("full"))
    if args.model:
        denoiser = load_denoiser(args.model)
    else:
        torch.manual_seed(0)
        cfg = TrainingConfig(device="cpu")
        denoiser = Denoiser(DenoisingNet(cfg), cfg, 0, torch.device("cpu"))
    mpx = args.size * args.size / 1e6
    color = np.clip(np.nan_to_num(buffers["color"]), 0, None)
    albedo = np.clip(buffers["albedo"], 0, 1)
    normal = np.clip(buffers["normal"], -1, 1)
    ours, oidn = (s / mpx for s in _seconds(
        [lambda: denoiser.denoise(buffers),
         lambda: pyoidn.denoise(color, albedo=albedo, normal=normal, hdr=True, quality="high")], args.repeats))
    print(f"{args.size}x{args.size} from {source}; torch threads {torch.get_num_threads()}", file=sys.stderr)
    print(f"ours {ours:.3f} s/Mpx ({args.model or 'default config, untrained'})", file=sys.stderr)
    print(f"oidn {oidn:.3f} s/Mpx (quality high, hdr, albedo + normal)", file=sys.stderr)
    print(json.dumps({"ratio": round(ours / oidn, 3), "ours_s_per_mpx": round(ours, 4),
                      "oidn_s_per_mpx": round(oidn, 4), "size": args.size, "source": source,
                      "model": args.model or "default", "torch_threads": torch.get_num_threads()}))


if __name__ == "__main__":
    main()
