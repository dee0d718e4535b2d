"""NFOR: ours against Tungsten's C++ NFOR on the same half buffers, and against classical baselines.

Modes (all end with the comparison on one pair of half buffers):

- default: one item of the quickstart perturbation space (living room) rendered at ``--size``:
  both halves at 8/16/32/128 spp each and a path-traced reference at ``--reference-spp`` from an
  independent seed; prints the relMSE of the noisy mean, a Gaussian blur, plain NL-means and
  NFOR per total spp, then compares at ``--spp`` total samples per pixel;
- ``--write-npz PATH``: the same render, and the rung at ``--spp`` is written to PATH (npz, keys
  below) and to the EXRs Tungsten reads, in the folder PATH without its suffix + ``_exr``;
- ``--npz PATH``: a user-supplied npz, nothing rendered (any pair of implementations can be
  compared on the same input).

npz keys, every array (H, W, C) float32 linear, halves A and B of independent samples:
``colorA``, ``colorB`` (C = 3); ``albedoA/B`` (3), ``normalA/B`` (3), ``depthA/B`` (1, scene
units), ``visibilityA/B`` (1); and for each of those ``<name>VarianceA``, ``<name>VarianceB``:
the variance of that half's per-pixel mean. Optional ``reference`` (H, W, 3) for the relMSE.

Tungsten (tunabrain/tungsten, ``src/denoiser/``) was run through a local driver built outside
this repository: Tungsten's own ``nforDenoiser`` function from ``denoiser.cpp`` compiled with
``Regression.cpp``, ``thread/ThreadUtils.cpp``, ``thread/ThreadPool.cpp`` and ``Logging.cpp``
(``g++ -O3 -DNDEBUG -msse4.2``, Eigen 3.4: what Tungsten's CMake builds for a release, AVX being off
by default; and, a stronger baseline, ``-march=native``, AVX-512 here), and a main that
loads the EXRs below with OpenEXR, starts ``THREADS`` pool threads and prints
``Filter time: <seconds>s`` around ``nforDenoiser`` alone (as Tungsten's ``denoiser`` does). Pass
it as ``--tungsten BIN``; it is called as ``BIN DIR THREADS OUT.exr``. DIR holds Tungsten's
names: ``color{A,B,Variance}.exr`` and ``color.exr`` ((A + B) / 2) and the same for albedo,
normal, depth, visibility (features in that order, each channel a scalar feature, D = 8 as ours),
channels R, G, B (Y for one-channel buffers), float32. ``*Variance`` is the variance of the
full-buffer mean, (var_A + var_B) / 4, Tungsten's convention; depth is divided by its maximum
(its variance by the square), as ours does itself.

Times are wall seconds of the filter alone, medians over ``--repeats`` alternating rounds, at 1 and
2 threads (``torch.set_num_threads`` for ours: NFOR's block workers; pool threads for Tungsten's),
and CPU seconds at 1 thread (``time.process_time`` for ours, ``std::clock`` in the driver, printed
as ``Filter CPU time: <seconds>s``): on a shared, loaded machine wall times are mostly noise.

    .venv/bin/python benchmarks/nfor.py [--quick] [--npz IN.npz | --write-npz OUT.npz] [--tungsten BIN]
Last stdout line: {"ratio_vs_tungsten", "ratio_vs_tungsten_2t", "ratio_vs_tungsten_cpu", "relmse_ratio",
                   "ours_s_per_mpx_1t", "ours_s_per_mpx_2t", "ours_s_per_mpx_cpu1", "tungsten_s_per_mpx_1t",
                   "tungsten_s_per_mpx_2t", "tungsten_s_per_mpx_cpu1", "ours_relmse", "tungsten_relmse",
                   "size", "spp", "rows", "reference_spp", "peak_rss_mb"}
(``ratio_*``: our time / Tungsten's; ``relmse_ratio``: our relMSE / Tungsten's; Tungsten's fields
and the ratios are null without ``--tungsten``, relMSE fields without a reference; ``rows``: the
per-spp table of the rendering modes, [] with ``--npz``).
"""
from __future__ import annotations

import argparse
import json
import re
import resource
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from pipeline.core.threads import configure_openmp  # noqa: E402

configure_openmp()  # before torch loads libgomp

import numpy as np  # noqa: E402
import OpenEXR  # noqa: E402

HALF_SPPS = [8, 16, 32, 128]
#: Buffers of each half, the features in the order both denoisers take them.
BUFFERS = ("color", "albedo", "normal", "depth", "visibility")
THREADS = (1, 2)


def halves_of(data: dict[str, np.ndarray]) -> tuple[dict, dict]:
    """npz arrays -> the two ``Item.half``-style dicts ``pipeline.nfor.nfor`` takes."""
    missing = [f"{n}{v}{h}" for n in BUFFERS for v in ("", "Variance") for h in "AB" if f"{n}{v}{h}" not in data]
    if missing:
        raise SystemExit(f"npz lacks keys {missing}; see this benchmark's docstring for the layout")
    return tuple({k: np.asarray(data[f"{n}{v}{h}"], dtype=np.float32) for n in BUFFERS
                  for v, k in (("", n), ("Variance", n + "_var"))} for h in "AB")


def npz_arrays(a: dict, b: dict, reference: np.ndarray | None) -> dict[str, np.ndarray]:
    out = {f"{n}{v}{h}": half[k] for h, half in (("A", a), ("B", b)) for n in BUFFERS
           for v, k in (("", n), ("Variance", n + "_var"))}
    return out | ({"reference": reference} if reference is not None else {})


def _write_rgb_exr(path: Path, image: np.ndarray) -> None:
    from pipeline.core.atomic import atomic_path

    names = ("R", "G", "B") if image.shape[-1] == 3 else ("Y",)
    channels = {n: np.ascontiguousarray(image[..., c], dtype=np.float32) for c, n in enumerate(names)}
    with OpenEXR.File({"compression": OpenEXR.NO_COMPRESSION, "type": OpenEXR.scanlineimage}, channels) as f, \
            atomic_path(path) as tmp:
        f.write(str(tmp))


def write_tungsten_exrs(a: dict, b: dict, folder: Path) -> None:
    """Tungsten's input files (names and conventions in the module docstring) into ``folder``."""
    folder.mkdir(parents=True, exist_ok=True)
    scale = max(float(a["depth"].max()), float(b["depth"].max())) or 1.0
    for name in BUFFERS:
        div = scale if name == "depth" else 1.0
        _write_rgb_exr(folder / f"{name}A.exr", a[name] / div)
        _write_rgb_exr(folder / f"{name}B.exr", b[name] / div)
        _write_rgb_exr(folder / f"{name}.exr", 0.5 * (a[name] + b[name]) / div)
        _write_rgb_exr(folder / f"{name}Variance.exr", 0.25 * (a[name + "_var"] + b[name + "_var"]) / (div * div))


def _read_rgb_exr(path: Path) -> np.ndarray:
    with OpenEXR.File(str(path), separate_channels=True) as f:
        ch = f.channels()
        return np.stack([ch[n].pixels for n in "RGB"], axis=-1).astype(np.float32)


def run_tungsten(binary: str, folder: Path, threads: int) -> tuple[float, float | None, np.ndarray]:
    """Tungsten's filter wall and CPU seconds (as the driver prints them; CPU None when it does
    not) and its result (H, W, 3)."""
    out = folder / f"tungsten_{threads}t.exr"
    proc = subprocess.run([binary, str(folder), str(threads), str(out)], capture_output=True, text=True, check=True)
    wall = re.search(r"Filter time: ([0-9.]+)s", proc.stdout)
    cpu = re.search(r"Filter CPU time: ([0-9.]+)s", proc.stdout)
    if not wall:
        raise SystemExit(f"{binary} printed no 'Filter time': {proc.stdout[-500:]} {proc.stderr[-500:]}")
    return float(wall.group(1)), float(cpu.group(1)) if cpu else None, _read_rgb_exr(out)


def render_item(size: int, item: int, ref_spp: int):
    """The quickstart space's item ``item`` at ``size`` px: its ladder and its reference."""
    from pipeline.perturb import render_seeds, sample_perturbation
    from pipeline.render.ladder import render_ladder, render_reference
    from pipeline.render.scene import RENDER_LOCK, render_scene
    from pipeline.scenes import apply_perturbation
    from schemas.io import load

    cfg = load(Path(__file__).resolve().parents[1] / "configs" / "quickstart.yaml").dataset
    cfg.render.width = cfg.render.height = size
    space = cfg.spaces[0].space
    scene, _ = render_scene(space, cfg.render)
    seed_ladder, seed_ref = render_seeds(space.seed, item, 2)
    with RENDER_LOCK:
        apply_perturbation(scene, sample_perturbation(space, item))
        ladder = render_ladder(scene, HALF_SPPS, seed_ladder)
        reference, _, ref_s = render_reference(scene, ref_spp, seed_ref)
    print(f"living room item {item}, {size}x{size}: ladder {ladder.seconds:.1f} s, "
          f"reference {ref_spp} spp {ref_s:.1f} s", file=sys.stderr)
    return ladder, reference


def spp_rows(ladder, reference: np.ndarray) -> list[dict]:
    """relMSE of the noisy mean, Gaussian, NL-means and NFOR per rung, NFOR's s/Mpx."""
    from pipeline.nfor import nfor
    from pipeline.nfor.baselines import gaussian_denoise, nlmeans_denoise
    from pipeline.score.metrics import relmse

    mpx = reference.shape[0] * reference.shape[1] / 1e6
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
              f"{row['nfor_s_per_mpx']:.1f} s/Mpx", file=sys.stderr)
    return rows


def compare(a: dict, b: dict, reference: np.ndarray | None, tungsten: str | None, folder: Path | None,
            repeats: int) -> dict:
    """Ours and Tungsten's at 1 and 2 threads, alternating rounds: medians in s/Mpx (wall, and CPU
    at 1 thread), relMSE."""
    import torch

    from pipeline.nfor import nfor
    from pipeline.score.metrics import relmse

    mpx = a["color"].shape[0] * a["color"].shape[1] / 1e6
    if tungsten:
        write_tungsten_exrs(a, b, folder)
    times: dict[tuple[str, int | str], list[float]] = {}
    results = {}
    for _ in range(repeats):
        for n in THREADS:
            torch.set_num_threads(n)
            t0, c0 = time.perf_counter(), time.process_time()
            results["ours"] = nfor(a, b, device="cpu").color
            times.setdefault(("ours", n), []).append(time.perf_counter() - t0)
            if n == 1:
                times.setdefault(("ours", "cpu1"), []).append(time.process_time() - c0)
            if tungsten:
                wall, cpu, results["tungsten"] = run_tungsten(tungsten, folder, n)
                times.setdefault(("tungsten", n), []).append(wall)
                if cpu is not None and n == 1:
                    times.setdefault(("tungsten", "cpu1"), []).append(cpu)
    s_per_mpx = {key: statistics.median(v) / mpx for key, v in times.items()}
    err = {k: (relmse(v, reference) if reference is not None else None) for k, v in results.items()}
    ratio = (lambda n: round(s_per_mpx[("ours", n)] / s_per_mpx[("tungsten", n)], 3)) if tungsten else None
    out = {"ratio_vs_tungsten": ratio(1) if ratio else None, "ratio_vs_tungsten_2t": ratio(2) if ratio else None,
           "ratio_vs_tungsten_cpu": (ratio("cpu1") if ratio and ("tungsten", "cpu1") in s_per_mpx else None),
           "relmse_ratio": (round(err["ours"] / err["tungsten"], 3)
                            if tungsten and reference is not None else None)}
    for who in ("ours", "tungsten"):
        for n in (*THREADS, "cpu1"):
            v = s_per_mpx.get((who, n))
            out[f"{who}_s_per_mpx_{n if n == 'cpu1' else f'{n}t'}"] = round(v, 2) if v is not None else None
        out[f"{who}_relmse"] = round(err[who], 6) if err.get(who) is not None else None
    print(f"ours {out['ours_s_per_mpx_1t']} / {out['ours_s_per_mpx_2t']} s/Mpx (1 / 2 threads), relMSE "
          f"{out['ours_relmse']}; tungsten {out['tungsten_s_per_mpx_1t']} / {out['tungsten_s_per_mpx_2t']} s/Mpx, "
          f"relMSE {out['tungsten_relmse']}", file=sys.stderr)
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="64x64, a 1024-spp reference, one round")
    ap.add_argument("--size", type=int, help="image side in pixels (default 128, 64 with --quick)")
    ap.add_argument("--spp", type=int, default=32, choices=[2 * h for h in HALF_SPPS],
                    help="total spp of the compared rung (default 32)")
    ap.add_argument("--reference-spp", type=int, help="reference spp (default 4096, 1024 with --quick)")
    ap.add_argument("--item", type=int, default=0, help="perturbation index of the quickstart space")
    ap.add_argument("--npz", type=Path, help="compare on this npz of half buffers (keys in the docstring)")
    ap.add_argument("--write-npz", type=Path, help="write the rendered rung here (+ Tungsten's EXRs beside it)")
    ap.add_argument("--tungsten", help="Tungsten NFOR driver binary (called as BIN DIR THREADS OUT.exr)")
    ap.add_argument("--repeats", type=int, help="alternating timing rounds (default 3, 1 with --quick)")
    args = ap.parse_args()
    if args.npz and args.write_npz:
        ap.error("--npz reads an input, --write-npz renders one: give one of them")
    repeats = args.repeats or (1 if args.quick else 3)
    rows: list[dict] = []
    if args.npz:
        with np.load(args.npz) as data:
            a, b = halves_of(data)
            reference = np.asarray(data["reference"], dtype=np.float32) if "reference" in data else None
        ref_spp = None
    else:
        size = args.size or (64 if args.quick else 128)
        ref_spp = args.reference_spp or (1024 if args.quick else 4096)
        ladder, reference = render_item(size, args.item, ref_spp)
        rung = HALF_SPPS.index(args.spp // 2)
        a, b = ({k: v[rung] for k, v in ladder.halves[h].items()} for h in ("A", "B"))
        if args.write_npz:
            from pipeline.core.atomic import atomic_path

            with atomic_path(args.write_npz) as path, open(path, "wb") as f:
                np.savez(f, **npz_arrays(a, b, reference))
            write_tungsten_exrs(a, b, args.write_npz.with_name(args.write_npz.stem + "_exr"))
            print(f"wrote {args.write_npz} and its Tungsten EXRs", file=sys.stderr)
        rows = spp_rows(ladder, reference)
    with tempfile.TemporaryDirectory(prefix="nfor-bench-") as tmp:
        folder = args.write_npz.with_name(args.write_npz.stem + "_exr") if args.write_npz else Path(tmp) / "exr"
        headline = compare(a, b, reference, args.tungsten, folder, repeats)
    peak_mb = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
    print(json.dumps(headline | {"size": a["color"].shape[0], "spp": args.spp if not args.npz else None, "rows": rows,
                                 "reference_spp": ref_spp, "peak_rss_mb": round(peak_mb, 1)}))


if __name__ == "__main__":
    main()
