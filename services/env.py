"""Process environment for Prefect: must run before ``prefect`` is imported.

``configure_prefect`` is the embedded default (ephemeral SQLite server under the run's work
dir); ``configure_client`` is for commands that talk to a real server at ``PREFECT_API_URL``."""
from __future__ import annotations

import os
import sys
from pathlib import Path


def _quiet(logs: bool = True) -> None:
    os.environ.setdefault("PREFECT_SERVER_ANALYTICS_ENABLED", "false")
    if logs:
        os.environ.setdefault("PREFECT_LOGGING_LEVEL", "WARNING")


def configure_prefect(prefect_home: str | Path) -> None:
    """Point Prefect at ``prefect_home`` (ephemeral SQLite server there) unless the user set
    PREFECT_HOME / PREFECT_API_URL themselves."""
    if "prefect" in sys.modules and "PREFECT_HOME" not in os.environ:
        raise RuntimeError("configure_prefect() must run before prefect is imported")
    Path(prefect_home).mkdir(parents=True, exist_ok=True)
    os.environ.setdefault("PREFECT_HOME", str(Path(prefect_home).resolve()))
    _quiet()
    os.environ.setdefault("PREFECT_SERVER_EPHEMERAL_STARTUP_TIMEOUT_SECONDS", "90")


def configure_client(quiet_logs: bool = True) -> str | None:
    """Set up Prefect for a client of a real server (``quiet_logs``: warnings only; workers keep
    INFO so flow-run logs reach the UI); returns its API URL (PREFECT_API_URL from the
    environment or the active profile), None when unset: workers and remote submissions need a
    real server, not an ephemeral one."""
    _quiet(quiet_logs)
    from prefect.settings import PREFECT_API_URL

    return PREFECT_API_URL.value() or None
