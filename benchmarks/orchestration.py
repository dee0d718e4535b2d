"""Orchestration of generate-dataset: Prefect on one and on two local render processes, and
Prefect + Dask, against rendering the same items directly.

Each round renders N fresh items into a new store five ways:
  direct     `render_item` in a loop, as `python -m pipeline.dataset` does;
  direct-1c  the same with every thread of this process pinned to one core (one core's worth of
             rendering: the "one worker" of a 2-core machine);
  prefect-1  the `generate-dataset` flow rendering in its own process (`workers=1`);
  prefect-2  the flow on two local render processes (`workers=2`, the default on 2 cores):
             their start-up (spawn, imports, scene build) is inside every round;
  dask       the flow with prefect-dask's DaskTaskRunner on a distributed.LocalCluster of
             2 worker processes with one thread each (started once).
One warm-up run of each comes first; rounds alternate the modes and each mode's median wall time
is kept. Wall times include the flow run's creation and its final state. Items have the
default references (NFOR-style for training items, adaptive path traced for the last, a test
item), as datasets do.

Overhead per item, in percent of the direct time per item:
    ((wall_mode - wall_direct) / N) / (wall_direct / N) * 100
The Dask workers share the machine's cores (and the LLVM backend's threads), so their figure
includes the gain or loss of rendering two items at once; negative means faster than direct.

    .venv/bin/python benchmarks/orchestration.py [--quick]
Last stdout line: {"cores_2_over_1", "workers_2_over_1", "prefect_overhead_pct", "dask_overhead_pct",
"MODE_s_per_item" for each mode run, "items", ...}; `--preset library` runs direct and direct-1c only, on
items as configs/library.yaml renders them.
(``cores_2_over_1``: throughput of direct on every core / direct-1c, i.e. what the second core
adds; ``workers_2_over_1``: throughput of prefect-2 / prefect-1, two render processes over one,
each of which renders on every core)
"""
from __future__ import annotations

import argparse
import contextlib
import json
import os
import shutil
import statistics
import sys
import tempfile
import time
from collections.abc import Callable
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))
ALL_MODES = ("direct", "direct1c", "prefect", "prefect2", "dask")
#: items per run (the last one a test item where ``held_out``), image side, spp ladder, reference
#: spp, timed rounds, modes
PRESETS = {
    "full": {"items": 16, "size": 96, "ladder": [1, 2, 4, 8, 16], "ref_spp": 256, "rounds": 3, "modes": ALL_MODES,
             "held_out": 1},
    "quick": {"items": 6, "size": 48, "ladder": [1, 2, 4, 8], "ref_spp": 64, "rounds": 2, "modes": ALL_MODES,
              "held_out": 1},
    # items as configs/library.yaml renders them (128 x 128, ladder 1..32, NFOR-style training
    # references), one core against every core only
    "library": {"items": 6, "size": 128, "ladder": [1, 2, 4, 8, 16, 32], "ref_spp": 1024, "rounds": 2,
                "modes": ("direct", "direct1c"), "held_out": 0},
}


def _timed(fn: Callable[[], object]) -> float:
    t = time.perf_counter()
    fn()
    return time.perf_counter() - t


@contextlib.contextmanager
def pinned(cores: set[int]):
    """Every thread of this process (Dr.Jit's and torch's pools included) on ``cores`` inside
    the block; the previous affinity after it."""
    before = os.sched_getaffinity(0)

    def pin(to: set[int]) -> None:
        for tid in os.listdir("/proc/self/task"):
            with contextlib.suppress(OSError):  # a thread that ended meanwhile
                os.sched_setaffinity(int(tid), to)

    pin(cores)
    try:
        yield
    finally:
        pin(before)


def measure(tmp: Path, items: int, size: int, ladder: list[int], ref_spp: int,
            rounds: int, modes: tuple[str, ...], held_out: int) -> tuple[dict[str, list[float]], str]:
    """Wall times of each round by mode, and the Mitsuba variant; scratch files under ``tmp``."""
    from services.env import configure_prefect

    configure_prefect(tmp / "prefect")  # before prefect is imported
    from distributed import LocalCluster
    from prefect.server.api.server import SubprocessASGIServer
    from prefect.task_runners import ThreadPoolTaskRunner
    from prefect_dask import DaskTaskRunner

    from pipeline.core.variant import select_variant
    from pipeline.dataset import build_dataset
    from pipeline.flows.dataset import generate_dataset
    from schemas.io import load

    cfg = load(REPO / "configs" / "quickstart.yaml")
    cfg.work_dir = str(tmp)
    cfg.dataset.render.width = cfg.dataset.render.height = size
    cfg.dataset.render.spp_ladder = ladder
    cfg.dataset.render.reference_spp = ref_spp
    entry = cfg.dataset.spaces[0]
    entry.train_count, entry.validation_count, entry.test_count = items - held_out, 0, held_out
    variant = select_variant()

    def direct(path: str) -> None:
        build_dataset(path, cfg.dataset)

    def _pinned_direct(run: Callable[[str], None], path: str) -> None:
        with pinned({min(os.sched_getaffinity(0))}):
            run(path)

    runners: dict[str, Callable[[str], object]] = {
        "direct": direct, "direct1c": lambda path: _pinned_direct(direct, path)}
    walls: dict[str, list[float]] = {m: [] for m in modes}

    def rounds_of(runners: dict[str, Callable[[str], object]]) -> None:
        for r in range(-1, rounds):  # round -1: warm-up
            for mode in modes:
                wall = _timed(lambda run=runners[mode], path=str(tmp / f"{mode}{r}.zarr"): run(path))
                if r >= 0:
                    walls[mode].append(wall)

    if set(modes) <= set(runners):  # no flow runs: no server, no cluster
        rounds_of(runners)
        return walls, variant
    server = SubprocessASGIServer()  # the ephemeral server get_client() would start; shared with Dask
    server.start()
    env = {"PREFECT_API_URL": server.api_url, "PREFECT_LOGGING_LEVEL": "WARNING",
           "PREFECT_SERVER_ANALYTICS_ENABLED": "false"}
    threads = generate_dataset.with_options(task_runner=ThreadPoolTaskRunner())
    with LocalCluster(processes=True, n_workers=2, threads_per_worker=1, dashboard_address=":0",
                      env=env) as cluster:
        on_dask = generate_dataset.with_options(task_runner=DaskTaskRunner(address=cluster.scheduler_address))
        rounds_of({**runners,
                   "prefect": lambda path: threads(cfg, store_path=path, workers=1),
                   "prefect2": lambda path: threads(cfg, store_path=path, workers=2),
                   "dask": lambda path: on_dask(cfg, store_path=path)})
    server.stop()
    return walls, variant


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="fewer, smaller items and rounds (--preset quick)")
    ap.add_argument("--preset", choices=sorted(PRESETS), default=None,
                    help="full (default), quick, or library (library-size items; direct and direct-1c only)")
    args = ap.parse_args()
    preset = PRESETS[args.preset or ("quick" if args.quick else "full")]
    items, rounds = preset["items"], preset["rounds"]
    tmp = Path(tempfile.mkdtemp(prefix="mcdp-orchestration-"))
    try:
        walls, variant = measure(tmp, **preset)
    finally:
        shutil.rmtree(tmp, ignore_errors=True)

    per_item = {m: statistics.median(w) / items for m, w in walls.items()}
    overhead = {m: (per_item[m] - per_item["direct"]) / per_item["direct"] * 100 for m in walls}
    print(f"variant {variant}, {items} items of {preset['size']}x{preset['size']}, ladder {preset['ladder']}, "
          f"reference {preset['ref_spp']} spp, median of {rounds} rounds", file=sys.stderr)
    print(f"{'mode':8s} {'s/item':>8s} {'overhead/item':>14s} {'overhead %':>11s}", file=sys.stderr)
    for m in walls:
        print(f"{m:8s} {per_item[m]:8.3f} {per_item[m] - per_item['direct']:13.3f}s {overhead[m]:10.1f}%",
              file=sys.stderr)
    figures = {"cores_2_over_1": round(per_item["direct1c"] / per_item["direct"], 3)}
    if "prefect" in walls:
        figures.update({
            "workers_2_over_1": round(per_item["prefect"] / per_item["prefect2"], 3),
            "prefect_overhead_pct": round(overhead["prefect"], 1), "dask_overhead_pct": round(overhead["dask"], 1)})
    figures.update({f"{m}_s_per_item": round(v, 4) for m, v in per_item.items()})
    print(json.dumps({**figures, "items": items, "rounds": rounds, "resolution": preset["size"], "variant": variant}))

if __name__ == "__main__":
    main()
