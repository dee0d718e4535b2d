"""The pipeline's log records in Prefect run logs: the stages' ``pipeline.*`` loggers get a
handler that sends records made inside a flow or task run to that run (records made outside a
run are dropped), and progress events become lines such as ``render: 12/40`` (logger
``pipeline.progress``, API only: the CLI draws bars instead). The level is Prefect's
(``PREFECT_LOGGING_LEVEL``), so `mcdp run` stays as quiet as Prefect is there."""
from __future__ import annotations

import logging
import threading
import time

from prefect.context import get_run_context
from prefect.exceptions import MissingContextError
from prefect.logging.handlers import APILogHandler
from prefect.settings import PREFECT_LOGGING_LEVEL

from pipeline.core import progress

PIPELINE_LOGGER = "pipeline"
PROGRESS_LOGGER = "pipeline.progress"
#: Most one progress line per stage this often (the first and the last are always logged).
PROGRESS_EVERY_S = 10.0


class RunLogHandler(APILogHandler):
    """Prefect's API log handler for records made inside a run; others are dropped."""

    def emit(self, record: logging.LogRecord) -> None:
        if getattr(record, "flow_run_id", None) is None:
            try:
                get_run_context()
            except MissingContextError:
                return
        super().emit(record)


class _ProgressLines:
    """Progress events -> throttled log lines, per stage."""

    def __init__(self, logger: logging.Logger, every_s: float) -> None:
        self.logger, self.every_s = logger, every_s
        self.last: dict[str, float] = {}
        self.lock = threading.Lock()

    def __call__(self, stage: str, done: int, total: int) -> None:
        now = time.monotonic()
        with self.lock:
            due = stage not in self.last or done >= total or now - self.last[stage] >= self.every_s
            if not due:
                return
            self.last[stage] = now
        self.logger.info("%s: %d/%d", stage, done, total)


_attached: list[_ProgressLines] = []


def attach_pipeline_logs() -> None:
    """Send the pipeline's records and progress lines to the current run's logs, in this
    process, from now on (idempotent)."""
    if _attached:
        return
    level = logging.getLevelName(str(PREFECT_LOGGING_LEVEL.value()).upper())
    pipeline = logging.getLogger(PIPELINE_LOGGER)
    pipeline.addHandler(RunLogHandler())
    if pipeline.level == logging.NOTSET:
        pipeline.setLevel(level)
    lines = logging.getLogger(PROGRESS_LOGGER)
    lines.propagate = False  # not to the console: the CLI shows bars
    lines.setLevel(level)
    _attached.append(_ProgressLines(lines, PROGRESS_EVERY_S))
    progress.subscribe(_attached[0])
