"""Flow runs on the server: their tree (run + subflow runs + task runs), following one to its
end with progress bars, cancelling one. Exit codes of a final state: ``EXIT_CODES``."""
from __future__ import annotations

import asyncio
from collections import Counter
from dataclasses import dataclass, field
from uuid import UUID

from prefect.client.orchestration import PrefectClient, get_client
from prefect.client.schemas.filters import (
    FlowRunFilter,
    FlowRunFilterParentFlowRunId,
    TaskRunFilter,
    TaskRunFilterFlowRunId,
)
from prefect.client.schemas.objects import FlowRun, StateType
from prefect.client.schemas.responses import SetStateStatus
from prefect.settings import PREFECT_UI_URL
from prefect.states import Cancelling
from rich.console import Console
from rich.progress import BarColumn, MofNCompleteColumn, Progress, TaskID, TextColumn

#: Process exit code for each final flow-run state (2 stays "invalid input").
EXIT_CODES: dict[StateType, int] = {StateType.COMPLETED: 0, StateType.FAILED: 1,
                                    StateType.CANCELLED: 3, StateType.CRASHED: 4}


def run_url(run_id: UUID | str) -> str:
    """The flow run's page in the Prefect UI."""
    return f"{str(PREFECT_UI_URL.value()).rstrip('/')}/runs/flow-run/{run_id}"


def duration(seconds: float) -> str:
    """``3.2s``, ``1m26s``, ``2h05m``."""
    if seconds < 60:
        return f"{seconds:.1f}s"
    minutes = int(seconds // 60)
    return f"{minutes}m{int(seconds % 60):02d}s" if minutes < 60 else f"{minutes // 60}h{minutes % 60:02d}m"


def exit_code(state: StateType | None) -> int:
    return EXIT_CODES.get(state, 1) if state is not None else 1


@dataclass
class RunNode:
    """One flow run of the tree with the states of its own task runs."""

    run: FlowRun
    flow_name: str
    depth: int
    tasks: Counter[str] = field(default_factory=Counter)

    @property
    def state(self) -> str:
        return self.run.state.name if self.run.state else "Unknown"

    @property
    def label(self) -> str:
        return "  " * self.depth + self.flow_name

    @property
    def run_time(self) -> str:
        """The run's own time in a Running state, as the server counts it (not the time since it
        was submitted: waiting for a worker and starting its process are not in it)."""
        return duration(self.run.estimated_run_time.total_seconds())

    @property
    def done(self) -> int:
        return sum(n for s, n in self.tasks.items() if s in ("COMPLETED", "FAILED", "CRASHED", "CANCELLED"))

    def as_dict(self) -> dict:
        return {"id": str(self.run.id), "flow": self.flow_name, "name": self.run.name, "state": self.state,
                "tasks": dict(self.tasks), "run_time_s": round(self.run.estimated_run_time.total_seconds(), 3)}


async def snapshot(client: PrefectClient, run_id: UUID, flow_names: dict[UUID, str]) -> list[RunNode]:
    """The run and its subflow runs (depth first) with task-run counts by state type (a subflow
    counts as a task run of its parent). ``flow_names`` caches flow id -> name."""
    nodes: list[RunNode] = []

    async def visit(run: FlowRun, depth: int) -> None:
        if run.flow_id not in flow_names:
            flow_names[run.flow_id] = (await client.read_flow(run.flow_id)).name
        nodes.append(RunNode(run, flow_names[run.flow_id], depth))
        for child in await child_runs(client, run.id):
            await visit(child, depth + 1)

    await visit(await client.read_flow_run(run_id), 0)
    by_id = {n.run.id: n for n in nodes}
    for tr in await task_runs_of(client, list(by_id)):
        if tr.flow_run_id in by_id and tr.state_type is not None:
            by_id[tr.flow_run_id].tasks[tr.state_type.value] += 1
    return nodes


async def child_runs(client: PrefectClient, run_id: UUID) -> list[FlowRun]:
    """The subflow runs of flow run ``run_id``, oldest first."""
    children = await client.read_flow_runs(flow_run_filter=FlowRunFilter(
        parent_flow_run_id=FlowRunFilterParentFlowRunId(any_=[run_id])))
    return sorted(children, key=lambda r: r.created)


async def task_runs_of(client: PrefectClient, flow_run_ids: list[UUID], page: int = 200) -> list:
    """Every task run of the given flow runs (the API returns at most ``page`` a call)."""
    out: list = []
    while True:
        batch = await client.read_task_runs(
            task_run_filter=TaskRunFilter(flow_run_id=TaskRunFilterFlowRunId(any_=flow_run_ids)),
            limit=page, offset=len(out))
        out.extend(batch)
        if len(batch) < page:
            return out


async def read_tree(run_id: UUID) -> list[RunNode]:
    async with get_client() as client:
        return await snapshot(client, run_id, {})


async def follow(run_id: UUID, console: Console, poll_s: float = 1.0) -> list[RunNode]:
    """Show one progress bar per flow run of the tree (its task runs done / known, its own run
    time) and a line at each state change (with the run time at a final one), until the root run
    reaches a final state; returns the last tree."""
    flow_names: dict[UUID, str] = {}
    seen: dict[UUID, str] = {}
    rows: dict[UUID, TaskID] = {}
    columns = (TextColumn("{task.description:<24}"), BarColumn(), MofNCompleteColumn(),
               TextColumn("{task.fields[state]:<10}"), TextColumn("{task.fields[took]:>7}"))
    async with get_client() as client:
        with Progress(*columns, console=console) as bars:
            while True:
                nodes = await snapshot(client, run_id, flow_names)
                for n in nodes:
                    total = max(sum(n.tasks.values()), 1)
                    if n.run.id not in rows:
                        rows[n.run.id] = bars.add_task(n.label, total=total, state=n.state, took=n.run_time)
                    bars.update(rows[n.run.id], completed=n.done, total=total, state=n.state, took=n.run_time)
                for n in sorted(nodes, key=lambda n: -n.depth):  # a subflow's news before its parent's
                    if seen.get(n.run.id) != n.state:
                        seen[n.run.id] = n.state
                        final = n.run.state is not None and n.run.state.is_final()
                        bars.console.print(f"{n.flow_name}: {n.state}" + (f" in {n.run_time}" if final else ""),
                                           highlight=False)
                if nodes[0].run.state is not None and nodes[0].run.state.is_final():
                    return nodes
                await asyncio.sleep(poll_s)


async def cancel(run_id: UUID) -> tuple[bool, str]:
    """Ask the server to cancel the run (its worker stops it); (accepted, reason)."""
    async with get_client() as client:
        result = await client.set_flow_run_state(run_id, Cancelling(message="cancelled with mcdp cancel"))
    reason = getattr(result.details, "reason", None) or ""
    return result.status == SetStateStatus.ACCEPT, reason
