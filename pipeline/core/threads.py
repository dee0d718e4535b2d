"""CPU thread policy for the CPU-bound stages (NFOR, training, inference, OIDN): as many threads as
the cores this process may use, and threads that sleep instead of spinning when they wait.

On a shared CPU a spinning OpenMP thread burns the core another process needs and keeps its own
team waiting on the one thread that shares a core with that process: with 2 torch threads and a
second process holding one of 2 cores, NFOR ran 6-9x slower than with 1 thread.

- ``configure_openmp()`` puts ``OMP_WAIT_POLICY=PASSIVE`` into the environment and, when
  ``$MCDP_THREADS`` is set, ``OMP_NUM_THREADS`` to it (neither where already set). libgomp reads
  both once, when it is loaded, i.e. when torch is first imported: call it before that, at the
  top of an entry module. Child processes (render workers, Prefect and Dask workers started from
  this process) inherit the environment.
- ``cpu_threads(configured, share)``: ``configured`` if given, else ``$MCDP_THREADS``, else the
  cores in this process's affinity mask divided among ``share`` processes (at least 1).
- ``apply_threads(configured, share)`` sets torch's intra-op threads to that and returns it
  (pass it on to OIDN, whose CPU device takes its thread count when it is created).
"""
from __future__ import annotations

import os
import sys
import warnings

#: Environment variable that fixes the thread count of every CPU-bound stage of this process.
THREADS_ENV = "MCDP_THREADS"


def configure_openmp() -> None:
    """``OMP_WAIT_POLICY=PASSIVE`` and, when ``MCDP_THREADS`` is set, ``OMP_NUM_THREADS`` to it,
    unless the environment already sets them. Warns when torch is already imported: then they
    only reach child processes."""
    wanted = {"OMP_WAIT_POLICY": "PASSIVE"}
    if os.environ.get(THREADS_ENV, "").strip():
        wanted["OMP_NUM_THREADS"] = str(cpu_threads())
    missing = {k: v for k, v in wanted.items() if k not in os.environ}
    os.environ.update(missing)
    if missing and "torch" in sys.modules:
        warnings.warn(f"{', '.join(missing)} set after torch was imported: this process's OpenMP threads keep "
                      "their settings; call pipeline.core.threads.configure_openmp() before importing torch",
                      RuntimeWarning, stacklevel=2)


def available_cores() -> int:
    """Cores this process may run on (its affinity mask; all online cores where there is none)."""
    return len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count() or 1


def cpu_threads(configured: int | None = None, share: int = 1) -> int:
    """Threads for a CPU-bound stage: ``configured`` (a config value) if not None, else the
    ``MCDP_THREADS`` environment variable, else ``available_cores() // share`` (``share``: processes
    splitting this process's cores, e.g. the render workers of one machine), at least 1."""
    if configured is not None:
        if configured < 1:
            raise ValueError(f"threads must be >= 1, got {configured}; leave it unset to use the available cores")
        return configured
    env = os.environ.get(THREADS_ENV, "").strip()
    if env:
        if not env.isdigit() or int(env) < 1:
            raise ValueError(f"{THREADS_ENV}={env!r} is not a whole number >= 1; set e.g. {THREADS_ENV}=2 or unset it")
        return int(env)
    if share < 1:
        raise ValueError(f"share must be >= 1 process, got {share}")
    return max(1, available_cores() // share)


def apply_threads(configured: int | None = None, share: int = 1) -> int:
    """Set torch's intra-op CPU threads to ``cpu_threads(configured, share)``; returns the count."""
    import torch

    n = cpu_threads(configured, share)
    torch.set_num_threads(n)
    return n
