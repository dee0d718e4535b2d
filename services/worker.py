"""The process worker `mcdp serve` runs: it refuses a flow run whose parameters would not
validate or name a scene outside the server's scene roots before starting any process, can
stop taking work (``draining``), knows its in-flight flow runs (for ``services.drain``) and
when it last reached the API (for ``/health``)."""
from __future__ import annotations

import time
import warnings
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any
from uuid import UUID

from prefect.client.schemas.objects import FlowRun
from prefect.states import Failed
from prefect.workers.process import ProcessWorker, ProcessWorkerResult

from schemas.run import validate_view
from services.scene_roots import scene_problems
from services.served import config_problems


class _PidRecorder:
    """Passes a task status on and records the value it is started with (the flow run's pid)."""

    def __init__(self, inner: Any, record: Callable[[int], None]) -> None:
        self._inner, self._record = inner, record

    def started(self, value: Any = None) -> None:
        if isinstance(value, int):
            self._record(value)
        if self._inner is not None:
            self._inner.started(value)

    def __getattr__(self, name: str) -> Any:
        return getattr(self._inner, name)


def admission_problems(parameters: dict[str, Any], scene_roots: Sequence[Path], base: Path) -> list[str]:
    """Why a flow run with ``parameters`` must not start here: its ``config`` does not validate
    (as the view of the sections it holds), or names a scene that is neither built in nor under
    ``scene_roots`` (relative paths resolve against ``base``, where the run would start). Empty
    when it may start."""
    problems = config_problems(parameters)
    if problems or not isinstance(parameters.get("config"), dict):
        return problems
    return [f"config.{p}" for p in scene_problems(validate_view(parameters["config"]), scene_roots, base)]


@dataclass
class InFlight:
    """A flow run this worker runs, and the pid of its process group (None until it started)."""

    run: FlowRun
    pid: int | None = None


# Subclassing registers the class under ProcessWorker's type key "process" (the pools' type);
# Prefect warns about that override, which is intended here.
with warnings.catch_warnings():
    warnings.filterwarnings("ignore", message="Type 'McdpWorker'")

    class McdpWorker(ProcessWorker):
        """A process worker with admission checks, draining and a record of its in-flight flow runs."""

        def __init__(self, *args: Any, scene_roots: Sequence[Path] = (), **kwargs: Any) -> None:
            super().__init__(*args, **kwargs)
            self.scene_roots = list(scene_roots)
            self.draining = False
            self.in_flight: dict[UUID, InFlight] = {}
            self.last_poll: float | None = None  #: time.monotonic() of the last poll the API answered

        async def get_and_submit_flow_runs(self):  # type: ignore[override]
            if self.draining:
                return []
            return await super().get_and_submit_flow_runs()

        async def _get_scheduled_flow_runs(self):  # the one call of a poll to the API
            runs = await super()._get_scheduled_flow_runs()
            self.last_poll = time.monotonic()
            return runs

        def polled_within(self, seconds: float) -> bool:
            """True when the API answered a poll of this worker in the last ``seconds``."""
            return self.last_poll is not None and time.monotonic() - self.last_poll <= seconds

        async def run(self, flow_run, configuration, task_status=None):  # type: ignore[override]
            base = Path(configuration.working_dir or Path.cwd())
            problems = admission_problems(flow_run.parameters, self.scene_roots, base)
            if problems:
                return await self._refuse(flow_run, problems, task_status)
            entry = self.in_flight[flow_run.id] = InFlight(flow_run)
            recorder = _PidRecorder(task_status, lambda pid: setattr(entry, "pid", pid))
            try:
                return await super().run(flow_run, configuration, recorder)
            finally:
                self.in_flight.pop(flow_run.id, None)

        async def _refuse(self, flow_run, problems: list[str], task_status) -> ProcessWorkerResult:
            message = "refused by the worker before it started: " + "; ".join(problems)
            self.get_flow_run_logger(flow_run).error(message)
            await self.client.set_flow_run_state(flow_run.id, Failed(message=message), force=True)
            if task_status is not None:
                task_status.started(RuntimeError(message))  # not a pid: nothing was started
            return ProcessWorkerResult(status_code=0, identifier="refused")
