"""Server-side objects the deployments rely on: process work pools and the ``gpu`` limit.
Each is created when missing and left as it is otherwise (an operator may have resized it)."""
from __future__ import annotations

from prefect.client.orchestration import PrefectClient
from prefect.client.schemas.actions import GlobalConcurrencyLimitCreate, WorkPoolCreate
from prefect.exceptions import ObjectAlreadyExists
from prefect.workers.process import ProcessWorker

from pipeline.flows.scaling import GPU_LIMIT


async def ensure_work_pool(client: PrefectClient, name: str) -> bool:
    """Create process work pool ``name`` if missing; True when it was created."""
    try:
        await client.create_work_pool(WorkPoolCreate(
            name=name, type=ProcessWorker.type,
            base_job_template=ProcessWorker.get_default_base_job_template()))
    except ObjectAlreadyExists:
        return False
    return True


async def ensure_gpu_limit(client: PrefectClient, slots: int) -> bool:
    """Create the global concurrency limit ``gpu`` with ``slots`` slots if missing; True when
    it was created."""
    try:
        await client.create_global_concurrency_limit(GlobalConcurrencyLimitCreate(name=GPU_LIMIT, limit=slots))
    except ObjectAlreadyExists:
        return False
    return True


def visible_gpus() -> int:
    """Number of CUDA devices torch sees here (0 without CUDA)."""
    import torch

    return torch.cuda.device_count()
