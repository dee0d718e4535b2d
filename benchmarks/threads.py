"""2 threads against 1 while a second process holds a core: NFOR and model inference.

A burner process spins on one core for the whole run. Meanwhile a child process per OpenMP wait
policy, ``PASSIVE`` (ours: ``pipeline.core.threads.configure_openmp``) and libgomp's default
(spin, then sleep; the baseline), times both workloads at 1 and 2 torch threads, alternating, the
median of ``--repeats`` after one warm-up each; the two policies' children alternate for
``--rounds`` rounds and each figure is the median over the rounds.

- NFOR: ``pipeline.nfor.nfor`` on the halves of a synthetic item (``pipeline.store.synthetic``, 8 spp per
  half) at ``--nfor-size`` (or on ``--npz``, the layout of ``benchmarks/nfor.py``);
- inference: ``Denoiser.denoise`` of an untrained network of the default ``TrainingConfig``
  (the speed does not depend on the weights) on a synthetic item at ``--size`` (256).

    .venv/bin/python benchmarks/threads.py [--quick]
Last stdout line: {"nfor_ratio_2t_1t", "inference_ratio_2t_1t", "baseline_nfor_ratio_2t_1t",
                   "baseline_inference_ratio_2t_1t", "seconds": {policy: {workload: {"1", "2"}}}, ...}
(ratio: the 2-thread time / the 1-thread time under load; <= 1.0 means the second thread helps).
"""
from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
POLICIES = {"passive": "PASSIVE", "default": None}
WORKLOADS = ("nfor", "inference")
THREADS = (1, 2)


def child(args: argparse.Namespace) -> None:
    """Time both workloads at 1 and 2 threads in this process (its wait policy set by the parent)."""
    sys.path.insert(0, str(REPO))
    import numpy as np
    import torch

    from pipeline.nfor import nfor
    from pipeline.store.synthetic import synthetic_item
    from pipeline.train.checkpoint import Denoiser
    from pipeline.train.model import DenoisingNet
    from schemas.run import TrainingConfig

    if args.npz:
        sys.path.insert(0, str(REPO / "benchmarks"))
        from nfor import halves_of  # benchmarks/nfor.py

        with np.load(args.npz) as data:
            half_a, half_b = halves_of(data)
    else:
        item = synthetic_item(0, height=args.nfor_size, width=args.nfor_size, ladder=[8])
        half_a, half_b = item.half("A", 8), item.half("B", 8)
    buffers = synthetic_item(1, height=args.size, width=args.size, ladder=[4]).buffers(8)
    torch.manual_seed(0)
    cfg = TrainingConfig(device="cpu")
    denoiser = Denoiser(DenoisingNet(cfg), cfg, 0, torch.device("cpu"))
    work = {"nfor": lambda: nfor(half_a, half_b, device="cpu"), "inference": lambda: denoiser.denoise(buffers)}
    times: dict[str, dict[int, list[float]]] = {w: {n: [] for n in THREADS} for w in WORKLOADS}
    for n in THREADS:
        torch.set_num_threads(n)
        for fn in work.values():
            fn()  # warm-up at each thread count
    for _ in range(args.repeats):
        for w, fn in work.items():
            for n in THREADS:
                torch.set_num_threads(n)
                t0 = time.perf_counter()
                fn()
                times[w][n].append(time.perf_counter() - t0)
    print(json.dumps({w: {str(n): statistics.median(v) for n, v in per.items()} for w, per in times.items()}))


def _run_child(policy: str | None, argv: list[str]) -> dict:
    env = {k: v for k, v in os.environ.items() if k not in ("OMP_WAIT_POLICY", "OMP_NUM_THREADS", "MCDP_THREADS")}
    if policy:
        env["OMP_WAIT_POLICY"] = policy
    proc = subprocess.run([sys.executable, __file__, "--child", *argv], env=env, capture_output=True, text=True)
    if proc.returncode:
        raise SystemExit(f"child ({policy or 'default'} wait policy) failed:\n{proc.stderr[-2000:]}")
    return json.loads(proc.stdout.strip().splitlines()[-1])


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="one round of 2 repeats, NFOR at 48 px, inference at 128")
    ap.add_argument("--rounds", type=int, help="alternating rounds of the two policies (default 2, 1 with --quick)")
    ap.add_argument("--repeats", type=int, help="timed calls per workload and thread count (default 3, 2 quick)")
    ap.add_argument("--size", type=int, help="inference image side in pixels (default 256, 128 with --quick)")
    ap.add_argument("--nfor-size", type=int, help="NFOR image side in pixels (default 96, 48 with --quick)")
    ap.add_argument("--npz", type=Path, help="NFOR on these half buffers instead (keys as in benchmarks/nfor.py)")
    ap.add_argument("--child", action="store_true", help=argparse.SUPPRESS)
    args = ap.parse_args()
    args.rounds = args.rounds or (1 if args.quick else 2)
    args.repeats = args.repeats or (2 if args.quick else 3)
    args.size = args.size or (128 if args.quick else 256)
    args.nfor_size = args.nfor_size or (48 if args.quick else 96)
    if args.child:
        child(args)
        return
    if len(os.sched_getaffinity(0)) < 2:
        raise SystemExit("needs at least 2 cores in this process's affinity mask (one for the burner)")
    argv = ["--repeats", str(args.repeats), "--size", str(args.size), "--nfor-size", str(args.nfor_size)]
    argv += ["--npz", str(args.npz)] if args.npz else []
    burner = subprocess.Popen([sys.executable, "-c", "while True: pass"])
    try:
        rounds = {p: [] for p in POLICIES}
        for _ in range(args.rounds):
            for name, policy in POLICIES.items():
                rounds[name].append(_run_child(policy, argv))
    finally:
        burner.kill()
        burner.wait()
    seconds = {p: {w: {str(n): round(statistics.median(r[w][str(n)] for r in rs), 4) for n in THREADS}
                   for w in WORKLOADS} for p, rs in rounds.items()}
    ratio = {p: {w: round(s[w]["2"] / s[w]["1"], 3) for w in WORKLOADS} for p, s in seconds.items()}
    for p in POLICIES:
        for w in WORKLOADS:
            print(f"{p:8s} {w:9s} 1 thread {seconds[p][w]['1']:.3f} s, 2 threads {seconds[p][w]['2']:.3f} s: "
                  f"2t/1t {ratio[p][w]:.2f}", file=sys.stderr)
    print(json.dumps({"nfor_ratio_2t_1t": ratio["passive"]["nfor"],
                      "inference_ratio_2t_1t": ratio["passive"]["inference"],
                      "baseline_nfor_ratio_2t_1t": ratio["default"]["nfor"],
                      "baseline_inference_ratio_2t_1t": ratio["default"]["inference"],
                      "seconds": seconds, "nfor_size": None if args.npz else args.nfor_size,
                      "inference_size": args.size, "rounds": args.rounds, "repeats": args.repeats}))


if __name__ == "__main__":
    main()
