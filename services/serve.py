"""`mcdp serve`: register the deployments (with their work pools, the ``gpu`` limit and the
automations), then run process workers on the chosen pools until SIGTERM / Ctrl-C, which stops
them without orphaning a run (``services.drain``)."""
from __future__ import annotations

import asyncio
import os
import signal
from collections.abc import Callable, Sequence
from pathlib import Path
from uuid import UUID

from prefect.client.orchestration import get_client
from prefect.settings import PREFECT_WORKER_QUERY_SECONDS

from pipeline.flows.report_links import REPORTS_ROOT_ENV, REPORTS_URL_ENV
from schemas.run import RunConfig
from services import automations, deployments, infra
from services.deployments import Pool
from services.drain import drain
from services.http_server import FILES_PREFIX, start_http_server
from services.worker import McdpWorker

HEARTBEAT_ENV = "PREFECT_FLOWS_HEARTBEAT_FREQUENCY"


async def register(defaults: RunConfig | None, *, render_pool: Pool, nightly_cron: str, training_cron: str,
                   schedules: bool, working_dir: str, gpu_slots: int, resubmissions: int, zombie_after_s: float,
                   say: Callable[[str], None]) -> list[str]:
    """Create the work pools and the ``gpu`` limit if missing, apply every deployment, create or
    update the automations; returns the deployments' full names."""
    async with get_client() as client:
        for pool in deployments.POOLS.values():
            if await infra.ensure_work_pool(client, pool):
                say(f"created work pool {pool}")
        if await infra.ensure_gpu_limit(client, gpu_slots):
            say(f"created global concurrency limit gpu ({gpu_slots} slots)")
    names: list[str] = []
    resumable: list[UUID] = []
    for spec, dep in await deployments.build(defaults, render_pool=render_pool, nightly_cron=nightly_cron,
                                             training_cron=training_cron, schedules=schedules,
                                             working_dir=working_dir):
        deployment_id = await dep.aapply()
        names.append(f"{dep.flow_name}/{dep.name}")
        if spec.resumable:
            resumable.append(deployment_id)
    async with get_client() as client:
        for automation in (automations.resubmit_crashed(resumable, resubmissions),
                           automations.crash_zombies(zombie_after_s)):
            outcome = await automations.ensure_automation(client, automation)
            if outcome != "unchanged":
                say(f"{outcome} automation {automation.name!r}")
    return names


def serve_http(port: int, root: Path, public_url: str | None, healthy: Callable[[], bool]):
    """Start the HTTP server (/health, /files/) and point this process's flow runs' report
    links at it; returns the server."""
    server = start_http_server(port, root, healthy)
    os.environ.setdefault(REPORTS_ROOT_ENV, str(root.resolve()))
    os.environ.setdefault(REPORTS_URL_ENV, (public_url or f"http://localhost:{port}").rstrip("/") + FILES_PREFIX)
    return server


async def work(pools: Sequence[str], limit: int | None, grace_s: float, scene_roots: Sequence[Path],
               say: Callable[[str], None],
               started: Callable[[Sequence[McdpWorker]], None] = lambda _: None) -> list[UUID]:
    """Poll ``pools`` (work pool names) and run their flow runs as subprocesses (refusing specs
    with scenes outside ``scene_roots``) until SIGTERM or SIGINT; then drain (a second signal
    cuts the grace period short). Flow runs send heartbeats. ``started`` gets the workers once
    they exist. Returns the ids of the runs that were stopped."""
    os.environ.setdefault(HEARTBEAT_ENV, str(deployments.HEARTBEAT_S))
    workers = [McdpWorker(work_pool_name=p, limit=limit, scene_roots=scene_roots) for p in pools]
    started(workers)
    stop, hurry = asyncio.Event(), asyncio.Event()

    def on_signal() -> None:
        (hurry if stop.is_set() else stop).set()

    loop = asyncio.get_running_loop()
    for sig in (signal.SIGTERM, signal.SIGINT):
        loop.add_signal_handler(sig, on_signal)
    try:
        async with asyncio.TaskGroup() as group:
            running = [group.create_task(w.start(printer=say)) for w in workers]
            await stop.wait()
            stopped = await drain(workers, grace_s, say, hurry)
            for task in running:
                task.cancel()
    finally:
        for sig in (signal.SIGTERM, signal.SIGINT):
            loop.remove_signal_handler(sig)
    return stopped


async def until_signal() -> None:
    """Wait for SIGTERM or SIGINT."""
    stop = asyncio.Event()
    loop = asyncio.get_running_loop()
    for sig in (signal.SIGTERM, signal.SIGINT):
        loop.add_signal_handler(sig, stop.set)
    await stop.wait()


#: A worker is healthy while the API answered one of its polls within this many polling
#: intervals (the loop's jitter of up to 30 % and the poll's own time fit in the second).
HEALTHY_WITHIN_INTERVALS = 2


def polling(workers: Sequence[McdpWorker]) -> bool:
    """True while every worker takes work and the API answered its last poll in time (so a
    worker that cannot reach the server, or whose loop stopped, is unhealthy)."""
    window = HEALTHY_WITHIN_INTERVALS * PREFECT_WORKER_QUERY_SECONDS.value()
    return all(not w.draining and w.polled_within(window) for w in workers)
