"""Process environment for the embedded default: Prefect's home inside the run's work dir,
analytics off, quiet logs. Must run before ``prefect`` is imported."""
from __future__ import annotations

import os
from pathlib import Path


def configure_prefect(prefect_home: str | Path) -> None:
    """Point Prefect at ``prefect_home`` (ephemeral SQLite server there) unless the user set
    PREFECT_HOME / PREFECT_API_URL themselves."""
    if "prefect" in __import__("sys").modules and "PREFECT_HOME" not in os.environ:
        raise RuntimeError("configure_prefect() must run before prefect is imported")
    Path(prefect_home).mkdir(parents=True, exist_ok=True)
    os.environ.setdefault("PREFECT_HOME", str(Path(prefect_home).resolve()))
    os.environ.setdefault("PREFECT_SERVER_ANALYTICS_ENABLED", "false")
    os.environ.setdefault("PREFECT_LOGGING_LEVEL", "WARNING")
    os.environ.setdefault("PREFECT_SERVER_EPHEMERAL_STARTUP_TIMEOUT_SECONDS", "90")
