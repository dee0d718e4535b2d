"""Render worker processes on one machine: ``local_workers(n)`` starts ``n`` processes (each
renders one item at a time and keeps its scenes cached between items) and ``render`` sends items
to them; without a pool ``render`` renders in this process.

Mitsuba renders one item at a time per process (``pipeline.render.scene.RENDER_LOCK``) and a
process spends part of each item in single-threaded Python, zarr and NFOR work, so one process
per core keeps every core busy (each process's Dr.Jit pool keeps its default size). A worker
that dies (out of memory, killed) breaks the pool: the item in flight fails (the caller retries
it) and the next ``render`` starts fresh processes.
"""
from __future__ import annotations

import contextlib
import multiprocessing
import os
import threading
from collections.abc import Iterator
from concurrent.futures import ProcessPoolExecutor
from concurrent.futures.process import BrokenProcessPool

from pipeline.dataset.build import render_item
from pipeline.dataset.plan import PlannedItem
from schemas.run import DatasetConfig

#: torch threads of each worker process (NFOR references): one per process, the processes share
#: the cores. Dr.Jit keeps its own pool (a pool of one thread deadlocks Mitsuba's EXR loading).
WORKER_THREADS = 1
_pool: ProcessPoolExecutor | None = None
_size = 0
_lock = threading.Lock()


#: Environment variable: how many local render processes a dataset run uses by default.
WORKERS_ENV = "MCDP_RENDER_WORKERS"


def default_workers() -> int:
    """``$MCDP_RENDER_WORKERS``, else 1: one process already renders on every core (Dr.Jit's
    LLVM backend and Mitsuba's thread pool); on 2 cores two processes rendered library items at
    the same throughput (1.00x) after a 9 s start-up, and 0.85x on short runs
    (benchmarks/orchestration.py). More help where one renderer does not fill the machine."""
    if os.environ.get(WORKERS_ENV):
        return max(1, int(os.environ[WORKERS_ENV]))
    return 1


def _init_worker() -> None:
    """In each worker process, before anything renders: ``WORKER_THREADS`` torch threads."""
    import torch

    torch.set_num_threads(WORKER_THREADS)


def _start(n: int) -> ProcessPoolExecutor:
    # spawn: a fork of a process holding Mitsuba/zarr threads can deadlock. Workers inherit the
    # environment: OpenMP must wait passively there (set before torch loads in the child).
    os.environ.setdefault("OMP_WAIT_POLICY", "PASSIVE")
    return ProcessPoolExecutor(n, mp_context=multiprocessing.get_context("spawn"), initializer=_init_worker)


@contextlib.contextmanager
def local_workers(n: int) -> Iterator[int]:
    """Render through ``n`` worker processes inside the block (``n`` <= 1: in this process);
    yields how many items may render at once. The processes stop when the block ends."""
    global _pool, _size
    if n <= 1:
        yield 1
        return
    with _lock:
        if _pool is not None:
            raise RuntimeError("local render workers are already running in this process")
        _pool, _size = _start(n), n
    try:
        yield n
    finally:
        with _lock:
            pool, _pool = _pool, None
        if pool is not None:
            pool.shutdown(wait=True, cancel_futures=True)


def render(store_path: str, cfg: DatasetConfig, item: PlannedItem) -> dict:
    """``render_item`` on a worker process of ``local_workers`` when one is running, else here."""
    global _pool
    pool = _pool
    if pool is None:
        return render_item(store_path, cfg, item)
    try:
        return pool.submit(render_item, store_path, cfg, item).result()
    except BrokenProcessPool:
        with _lock:
            if _pool is pool:
                _pool = _start(_size)
        pool.shutdown(wait=False, cancel_futures=True)
        raise
