"""Server, network and auth failures as one line with exit 5; `--debug` keeps the traceback."""
import socket
import subprocess
import sys
from pathlib import Path

import httpx

from services.errors import EXIT_SERVER, describe
from tests.conftest import REPO

MCDP = str(Path(sys.executable).with_name("mcdp"))
RUN = "5eff9a45-f73d-4636-8110-d5ebda99f556"


def _response(code: int, body: dict) -> httpx.Response:
    request = httpx.Request("GET", "http://srv:4200/api/flow_runs/x")
    return httpx.Response(code, json=body, request=request)


def test_status_errors_name_the_url_and_the_fix():
    unauthorized = httpx.HTTPStatusError("401", request=_response(401, {}).request,
                                         response=_response(401, {"exception_message": "Unauthorized"}))
    line = describe(unauthorized)
    assert "401" in line and "http://srv:4200/api/flow_runs/x" in line and "PREFECT_API_AUTH_STRING" in line
    mismatch = _response(422, {"detail": "extra fields not permitted"})
    assert "extra fields not permitted" in describe(httpx.HTTPStatusError("422", request=mismatch.request,
                                                                          response=mismatch))
    assert "server's log" in describe(httpx.HTTPStatusError("500", request=mismatch.request,
                                                            response=_response(500, {})))


def test_connection_errors_inside_exception_groups_are_found():
    request = httpx.Request("GET", "http://srv:4200/api/health")
    group = ExceptionGroup("workers", [httpx.ConnectError("Connection refused", request=request)])
    line = describe(group)
    assert line.startswith("cannot reach the Prefect server at http://srv:4200/api/health (Connection refused)")
    assert "PREFECT_API_URL" in line
    assert "timed out" in describe(httpx.ReadTimeout("read", request=request))
    assert describe(ValueError("a bug")) is None


def _closed_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def test_an_unreachable_server_is_one_line_and_exit_5_and_debug_shows_the_traceback(tmp_path):
    env = {"PATH": "/usr/bin:/bin", "HOME": str(tmp_path), "PREFECT_HOME": str(tmp_path / "prefect"),
           "PREFECT_API_URL": f"http://127.0.0.1:{_closed_port()}/api", "PYTHONPATH": str(REPO)}
    res = subprocess.run([MCDP, "status", RUN], env=env, capture_output=True, text=True, timeout=120)
    assert res.returncode == EXIT_SERVER
    lines = res.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("error: cannot reach the Prefect server at http://127.0.0.1:")
    res = subprocess.run([MCDP, "--debug", "status", RUN], env=env, capture_output=True, text=True, timeout=120)
    assert res.returncode not in (0, EXIT_SERVER) and "Traceback" in res.stderr + res.stdout


def test_prefect_records_of_errors_the_command_reports_are_hidden():
    import logging

    from pipeline.render.pruning import PruningError
    from pipeline.scenes.errors import SceneError
    from pipeline.store import StoreError
    from services.errors import HideReportedErrors

    hide = HideReportedErrors()

    def record(message: str, exc: BaseException | None = None) -> logging.LogRecord:
        info = (type(exc), exc, None) if exc is not None else None
        return logging.LogRecord("prefect.task_runs", logging.ERROR, __file__, 1, message, (), info)

    assert not hide.filter(record("Task run failed with exception: SceneError('x')", SceneError("x")))
    pruning = PruningError.__name__  # a SceneError subclass
    assert not hide.filter(record(f"Finished in state Failed('Task run encountered an exception {pruning}: x')"))
    assert not hide.filter(record("Encountered exception during execution: StoreError('busy')", StoreError("busy")))
    assert hide.filter(record("Task run failed with exception: KeyError('k')", KeyError("k")))
    assert hide.filter(record("Finished in state Failed('Task run encountered an exception KeyError: k')"))
    assert hide.filter(record("Finished in state Completed()"))
