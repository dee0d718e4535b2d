"""Where tasks run and what they hold: the Dask cluster (``MCDP_DASK_ADDRESS``), Dask's ``GPU``
resource for CUDA work, and a slot of Prefect's global concurrency limit ``gpu``."""
from __future__ import annotations

import contextlib
import os
from collections.abc import Iterator

import dask
from prefect.concurrency.sync import concurrency
from prefect.task_runners import TaskRunner, ThreadPoolTaskRunner

DASK_ADDRESS_ENV = "MCDP_DASK_ADDRESS"
GPU_LIMIT = "gpu"


def dask_address() -> str | None:
    """Scheduler address of the Dask cluster to run render/patch tasks on, if one is set."""
    return os.environ.get(DASK_ADDRESS_ENV) or None


def task_runner() -> TaskRunner:
    """A ``DaskTaskRunner`` on the cluster at ``MCDP_DASK_ADDRESS``, else a local thread pool.
    Read when a flow module is imported, i.e. once per flow-run process."""
    address = dask_address()
    if address is None:
        return ThreadPoolTaskRunner()
    from prefect_dask import DaskTaskRunner

    return DaskTaskRunner(address=address)


def is_cuda(variant: str) -> bool:
    return variant.startswith("cuda")


@contextlib.contextmanager
def gpu_placement(gpu: bool) -> Iterator[None]:
    """Around ``task.submit``: Dask schedules the task only on workers started with
    ``--resources GPU=1`` (a no-op without Dask or without ``gpu``)."""
    with dask.annotate(resources={"GPU": 1}) if gpu else contextlib.nullcontext():
        yield


@contextlib.contextmanager
def gpu_slot(gpu: bool) -> Iterator[None]:
    """Inside a GPU-bound task: hold one slot of the global concurrency limit ``gpu`` (a no-op
    for CPU work; Prefect warns and goes on where the limit does not exist)."""
    with concurrency(GPU_LIMIT, occupy=1) if gpu else contextlib.nullcontext():
        yield
