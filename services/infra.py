"""Server-side objects the deployments rely on: process work pools and the ``gpu`` limit.
Each is created when missing and left as it is otherwise (an operator may have resized it);
existence is read first, so re-registering leaves no conflict errors in the server's log."""
from __future__ import annotations

from prefect.client.orchestration import PrefectClient
from prefect.client.schemas.actions import GlobalConcurrencyLimitCreate, WorkPoolCreate
from prefect.exceptions import ObjectAlreadyExists, ObjectNotFound
from prefect.workers.process import ProcessWorker

from pipeline.flows.scaling import GPU_LIMIT

#: The only job variables a deployment or a flow run may set: no per-run ``command`` or ``env``
#: (a submitter could otherwise run anything on a worker).
JOB_VARIABLES = ("working_dir", "stream_output")


def job_template() -> dict:
    """Prefect's process job template cut down to ``JOB_VARIABLES`` (others are refused)."""
    template = ProcessWorker.get_default_base_job_template()
    variables = template["variables"]
    variables["properties"] = {k: v for k, v in variables["properties"].items() if k in JOB_VARIABLES}
    variables["additionalProperties"] = False
    template["job_configuration"] = {k: v for k, v in template["job_configuration"].items() if k in JOB_VARIABLES}
    return template


async def ensure_work_pool(client: PrefectClient, name: str) -> bool:
    """Create process work pool ``name`` (job template: ``job_template()``) if missing; True
    when it was created."""
    try:
        await client.read_work_pool(name)
        return False
    except ObjectNotFound:
        pass
    try:
        await client.create_work_pool(WorkPoolCreate(name=name, type=ProcessWorker.type,
                                                     base_job_template=job_template()))
    except ObjectAlreadyExists:  # another registrar was quicker
        return False
    return True


async def ensure_gpu_limit(client: PrefectClient, slots: int) -> bool:
    """Create the global concurrency limit ``gpu`` with ``slots`` slots if missing; True when
    it was created."""
    try:
        await client.read_global_concurrency_limit_by_name(GPU_LIMIT)
        return False
    except ObjectNotFound:
        pass
    try:
        await client.create_global_concurrency_limit(GlobalConcurrencyLimitCreate(name=GPU_LIMIT, limit=slots))
    except ObjectAlreadyExists:
        return False
    return True


def visible_gpus() -> int:
    """Number of CUDA devices torch sees here (0 without CUDA)."""
    import torch

    return torch.cuda.device_count()
