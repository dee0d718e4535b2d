"""Stopping `mcdp serve`'s workers without orphaning a run: stop taking work, give in-flight flow
runs a grace period, then stop their processes and make sure each run (with its subflow and
task runs) ends ``Crashed``, which the resubmission automation acts on."""
from __future__ import annotations

import asyncio
import os
import signal
import time
from collections.abc import Callable, Iterable, Sequence
from datetime import UTC, datetime
from uuid import UUID

from prefect.client.orchestration import PrefectClient, get_client
from prefect.client.schemas.objects import FlowRun, StateType, TaskRun
from prefect.logging.loggers import flow_run_logger
from prefect.states import Crashed

from services.runs import child_runs, task_runs_of
from services.worker import InFlight, McdpWorker

#: Seconds a stopped flow run's processes get between SIGTERM and SIGKILL.
KILL_WAIT_S = 10.0


def _signal_group(pid: int, sig: signal.Signals) -> None:
    """``sig`` to the process group a flow run's process leads (workers start each in its own
    session); nothing when it is gone."""
    try:
        os.killpg(pid, sig)
    except (ProcessLookupError, PermissionError):
        pass


def _in_flight(workers: Sequence[McdpWorker]) -> dict[UUID, InFlight]:
    return {run_id: entry for w in workers for run_id, entry in w.in_flight.items()}


def _stop(entries: Iterable[InFlight], sig: signal.Signals) -> None:
    for entry in entries:
        if entry.pid is not None:
            _signal_group(entry.pid, sig)


async def _wait_idle(workers: Sequence[McdpWorker], seconds: float, hurry: asyncio.Event | None = None) -> None:
    deadline = time.monotonic() + seconds
    while _in_flight(workers) and time.monotonic() < deadline and not (hurry and hurry.is_set()):
        await asyncio.sleep(0.2)


#: States of a run that was in progress when its process stopped (a run already resubmitted is
#: Scheduled again and left alone).
IN_PROGRESS = {StateType.PENDING, StateType.RUNNING, StateType.CANCELLING}


def _in_progress(run: FlowRun | TaskRun, before: datetime) -> bool:
    state = run.state
    return state is not None and state.type in IN_PROGRESS and state.timestamp < before


async def crash_tree(client: PrefectClient, run_id: UUID, message: str, before: datetime) -> None:
    """Mark every task run and subflow run under flow run ``run_id``, then the run itself,
    ``Crashed`` with ``message`` where it is still in the state it was in ``before`` its process
    was stopped (a resubmitted attempt's states are newer and never touched)."""
    for child in await child_runs(client, run_id):
        await crash_tree(client, child.id, message, before)
    for tr in await task_runs_of(client, [run_id]):
        if _in_progress(tr, before):
            await client.set_task_run_state(tr.id, Crashed(message=message), force=True)
    run = await client.read_flow_run(run_id)
    if _in_progress(run, before):
        await client.set_flow_run_state(run_id, Crashed(message=message), force=True)


async def drain(workers: Sequence[McdpWorker], grace_s: float, say: Callable[[str], None],
                hurry: asyncio.Event | None = None) -> list[UUID]:
    """Stop taking work, wait up to ``grace_s`` (cut short by ``hurry``) for in-flight flow runs,
    stop the rest (SIGTERM, then SIGKILL after ``KILL_WAIT_S``) and mark them ``Crashed``;
    returns the ids of the runs that were stopped."""
    for w in workers:
        w.draining = True
    if _in_flight(workers):
        say(f"stopping: no new flow runs; waiting up to {grace_s:g} s for {len(_in_flight(workers))} in flight")
        await _wait_idle(workers, grace_s, hurry)
    stopped = _in_flight(workers)
    if not stopped:
        return []
    say(f"stopping {len(stopped)} flow run(s) still running: {', '.join(map(str, stopped))}")
    message = (f"its worker was stopped (grace {grace_s:g} s); resumable deployments are resubmitted "
               "and resume from what they wrote")
    for entry in stopped.values():
        flow_run_logger(entry.run).warning(f"stopping this flow run: {message}")
    killed_at = datetime.now(UTC)
    _stop(stopped.values(), signal.SIGTERM)
    await _wait_idle(workers, KILL_WAIT_S)
    _stop(_in_flight(workers).values(), signal.SIGKILL)
    await _wait_idle(workers, KILL_WAIT_S)
    async with get_client() as client:
        for run_id in stopped:
            await crash_tree(client, run_id, message, killed_at)
    return list(stopped)
