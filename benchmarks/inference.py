"""Denoising speed of our model vs Intel OIDN on the same image, in seconds per megapixel, and of
OIDN running user weights (a TZA blob, ``pipeline.oidn.runtime``) vs OIDN's own network.

The image is a validation item of runs/quickstart/dataset.zarr (else a synthetic item) at its
lowest total spp, upscaled (nearest) to --size x --size. Ours: ``Denoiser.denoise`` end to end
(sanitising, pre-processing, tiling, network) of --model, by default the shipped
``models/library-full.pt`` (else an untrained default ``TrainingConfig`` network: the speed does
not depend on the weights). OIDN: ``pyoidn.denoise(color, albedo=..., normal=..., hdr=True,
quality='high')``. Both on the CPU with the same threads; one warm-up call each, then --repeats
rounds alternating ours and OIDN, medians.

OIDN with user weights, colour + albedo + normal at quality high, in the same alternating rounds:
``oidn_stock`` (OIDN's rt_hdr_alb_nrm), ``oidn_user`` (the shipped fine-tune
models/library-rt-hdr-alb-nrm.pt exported as TZA; without it that network with every weight
perturbed by a few percent; target within 5% of stock), and ``oidn_user_small`` (the shipped
small fine-tune, else rt_hdr_alb_nrm_small perturbed; target <= 0.45x ``oidn_user``).

    .venv/bin/python benchmarks/inference.py [--model CKPT] [--size 512] [--repeats 3] [--quick]
Last stdout line: {"ratio", "ours_s_per_mpx", "oidn_s_per_mpx", "user_vs_stock", "small_vs_default", ...};
ratio = ours / OIDN, user_vs_stock = oidn_user / oidn_stock, small_vs_default = oidn_user_small / oidn_user.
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


def _tuned_blob(name: str) -> tuple[bytes, str]:
    """(TZA, where from) of a fine-tune of OIDN's network ``name``: the shipped one
    (``models/library-NAME.pt``), else the stock weights each scaled by 1 + 3% noise (fixed seed)."""
    import torch

    from pipeline.oidn.engine import export_blobs
    from pipeline.oidn.network import from_weights, to_weights
    from pipeline.oidn.tza import write_tza
    from pipeline.oidn.weights import stock_weights
    from pipeline.train.oidn_export import oidn_network
    from pipeline.train.shipped import shipped_oidn

    if shipped_oidn(name).is_file():
        return export_blobs(oidn_network(str(shipped_oidn(name))))[""], shipped_oidn(name).name
    model, gen = from_weights(stock_weights(name)), torch.Generator().manual_seed(0)
    with torch.no_grad():
        for p in model.parameters():
            p.mul_(1 + 0.03 * torch.randn(p.shape, generator=gen))
    return write_tza(to_weights(model)), f"{name} perturbed"


def _oidn_runs(buffers: dict[str, np.ndarray], threads: int) -> tuple[list[Callable[[], object]], list[str]]:
    """Stock OIDN, user default weights, user small weights: colour + albedo + normal, quality
    high; and where the user weights came from."""
    from pipeline.oidn.runtime import run_filter

    images = {k: buffers[k] for k in ("color", "albedo", "normal")}
    (default, d_from), (small, s_from) = _tuned_blob("rt_hdr_alb_nrm"), _tuned_blob("rt_hdr_alb_nrm_small")
    return [lambda: run_filter(images, "high", threads, hdr=True),
            lambda: run_filter(images, "high", threads, default, hdr=True),
            lambda: run_filter(images, "high", threads, small, hdr=True)], [d_from, s_from]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--model", help="checkpoint (default: models/library-full.pt, else an untrained default network)")
    ap.add_argument("--size", type=int, default=512, help="image side in pixels")
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--quick", action="store_true", help="256 x 256, 2 repeats")
    args = ap.parse_args()
    if args.quick:
        args.size, args.repeats = 256, 2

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
    threads = torch.get_num_threads()
    runs, tuned = _oidn_runs(buffers, threads)
    ours, oidn, stock, user, small = (s / mpx for s in _seconds(
        [lambda: denoiser.denoise(buffers),
         lambda: pyoidn.denoise(color, albedo=albedo, normal=normal, hdr=True, quality="high"), *runs],
        args.repeats))
    print(f"{args.size}x{args.size} from {source}; torch threads {threads}", file=sys.stderr)
    print(f"ours {ours:.3f} s/Mpx ({args.model or 'default config, untrained'})", file=sys.stderr)
    print(f"oidn {oidn:.3f} s/Mpx (quality high, hdr, albedo + normal)", file=sys.stderr)
    print(f"oidn stock rt_hdr_alb_nrm {stock:.3f} s/Mpx, user weights (default) {user:.3f} s/Mpx "
          f"({user / stock:.3f}x, target <= 1.05x), user weights (small) {small:.3f} s/Mpx "
          f"({small / user:.3f}x default, target <= 0.45x); {threads} OIDN threads; user weights: "
          f"{', '.join(tuned)}", file=sys.stderr)
    print(json.dumps({"ratio": round(ours / oidn, 3), "ours_s_per_mpx": round(ours, 4),
                      "oidn_s_per_mpx": round(oidn, 4), "user_vs_stock": round(user / stock, 3),
                      "small_vs_default": round(small / user, 3), "oidn_stock_s_per_mpx": round(stock, 4),
                      "oidn_user_s_per_mpx": round(user, 4), "oidn_user_small_s_per_mpx": round(small, 4),
                      "size": args.size, "source": source, "model": args.model or "default",
                      "torch_threads": threads, "user_weights": tuned}))


if __name__ == "__main__":
    main()
