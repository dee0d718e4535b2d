"""Server, network and auth failures as one line: what failed, the URL and the fix. Commands
exit with ``EXIT_SERVER`` for them; `mcdp --debug ...` shows the traceback instead. And
``hide_reported_errors``: Prefect's console records of a failure that the command reports in one
line itself (``pipeline.core.errors``) are left out."""
from __future__ import annotations

import logging
import re

import httpx

from pipeline.core.errors import input_error_line, input_error_types

#: Exit code of a command that could not talk to the Prefect server (0-4 are run states and
#: invalid input).
EXIT_SERVER = 5

_AUTH_FIX = ("set PREFECT_API_AUTH_STRING=user:password to the server's PREFECT_SERVER_API_AUTH_STRING "
             "(compose: PREFECT_AUTH in docker/.env)")


def _leaf(exc: BaseException) -> BaseException:
    """The first non-group exception of (nested) exception groups."""
    while isinstance(exc, BaseExceptionGroup) and exc.exceptions:
        exc = exc.exceptions[0]
    return exc


def _detail(response: httpx.Response) -> str:
    try:
        body = response.json()
    except ValueError:
        return response.text[:200]
    if isinstance(body, dict):
        body = body.get("detail") or body.get("exception_message") or body
    return str(body)[:300]


def _status_line(response: httpx.Response) -> str:
    request = response.request
    what = f"{request.method} {request.url}"
    code = response.status_code
    if code == 401:
        return f"the Prefect server refused the request without valid credentials (401 Unauthorized) at {what}: " \
               f"{_AUTH_FIX}"
    if code == 403:
        return f"the Prefect server forbade {what} (403 Forbidden): check PREFECT_API_AUTH_STRING / PREFECT_API_KEY"
    if code == 422:
        return (f"the Prefect server rejected {what} (422): {_detail(response)}; if the request looks right, "
                "the server's Prefect version may differ from this client's (`prefect version` on both)")
    if code >= 500:
        return f"the Prefect server failed on {what} ({code}): see the server's log, then retry"
    return f"the Prefect server answered {code} to {what}: {_detail(response)}"


def describe(exc: BaseException) -> str | None:
    """One line for a failure to talk to the Prefect server, None for any other exception."""
    exc = _leaf(exc)
    response = getattr(exc, "response", None)
    if isinstance(exc, httpx.HTTPStatusError) or isinstance(response, httpx.Response):
        return _status_line(response)
    if isinstance(exc, httpx.RequestError):
        try:
            url = str(exc.request.url)
        except RuntimeError:  # a request error raised without its request
            url = "the API"
        reason = str(exc) or type(exc).__name__
        if isinstance(exc, httpx.TimeoutException):
            return f"timed out talking to the Prefect server at {url} ({reason}): check that it is up and " \
                   "reachable from here (PREFECT_API_URL)"
        return f"cannot reach the Prefect server at {url} ({reason}): start it (`prefect server start`, or " \
               "`docker compose up -d` in docker/) or point PREFECT_API_URL at it"
    return None


def _subclasses(kind: type) -> list[type]:
    return [kind, *(c for sub in kind.__subclasses__() for c in _subclasses(sub))]


class HideReportedErrors(logging.Filter):
    """Drops records whose exception is an input error, and Prefect's state lines naming one
    ("... encountered an exception SceneError: ..."): the command prints that error in one line."""

    def filter(self, record: logging.LogRecord) -> bool:
        if record.exc_info and record.exc_info[1] is not None:
            return input_error_line(record.exc_info[1]) is None
        names = {c.__name__ for kind in (*input_error_types(), PermissionError) for c in _subclasses(kind)}
        found = re.search(r"exception:? (\w+)[(:]", record.getMessage())
        return found is None or found.group(1) not in names


def hide_reported_errors() -> None:
    """Add ``HideReportedErrors`` to the root logger's handlers (Prefect's console handler once
    Prefect is imported); idempotent."""
    for handler in logging.getLogger().handlers:
        if not any(isinstance(f, HideReportedErrors) for f in handler.filters):
            handler.addFilter(HideReportedErrors())
