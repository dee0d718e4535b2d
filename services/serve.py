"""`mcdp serve`: register the deployments, then run process workers on the chosen pools until
stopped (SIGINT or SIGTERM)."""
from __future__ import annotations

import asyncio
import signal
from collections.abc import Callable, Sequence

from prefect.client.orchestration import get_client
from prefect.workers.process import ProcessWorker

from schemas.run import RunConfig
from services import deployments, infra
from services.deployments import Pool


async def register(defaults: RunConfig | None, *, render_pool: Pool, nightly_cron: str, training_cron: str,
                   working_dir: str, gpu_slots: int, say: Callable[[str], None]) -> list[str]:
    """Create the work pools and the ``gpu`` limit if missing, apply every deployment; returns
    their full names."""
    async with get_client() as client:
        for pool in deployments.POOLS.values():
            if await infra.ensure_work_pool(client, pool):
                say(f"created work pool {pool}")
        if await infra.ensure_gpu_limit(client, gpu_slots):
            say(f"created global concurrency limit gpu ({gpu_slots} slots)")
    names = []
    for dep in await deployments.build(defaults, render_pool=render_pool, nightly_cron=nightly_cron,
                                       training_cron=training_cron, working_dir=working_dir):
        await dep.aapply()
        names.append(f"{dep.flow_name}/{dep.name}")
    return names


async def work(pools: Sequence[str], limit: int | None, say: Callable[[str], None]) -> None:
    """Poll ``pools`` (work pool names) and run their flow runs as subprocesses, forever."""
    workers = [ProcessWorker(work_pool_name=p, limit=limit) for p in pools]
    async with asyncio.TaskGroup() as group:
        for w in workers:
            group.create_task(w.start(printer=say))


def stop_on_sigterm() -> None:
    """Make SIGTERM stop the workers like Ctrl-C does (their flow-run processes are stopped)."""
    def _interrupt(_signum, _frame):
        raise KeyboardInterrupt

    signal.signal(signal.SIGTERM, _interrupt)
