"""Process environment for Prefect: must run before ``prefect`` is imported.

``configure_prefect`` is the embedded default (ephemeral SQLite server under the run's work
dir); ``configure_client`` is for commands that talk to a real server at ``PREFECT_API_URL``;
``load_secret_files`` reads secrets from files (``VAR_FILE``, as Docker secrets mount them)."""
from __future__ import annotations

import os
import sys
from pathlib import Path

#: Secrets that may come from a file instead: ``VAR_FILE=/run/secrets/x`` sets ``VAR`` to its content.
SECRET_VARIABLES = ("PREFECT_API_AUTH_STRING", "PREFECT_API_KEY", "PREFECT_SERVER_API_AUTH_STRING",
                    "PREFECT_SERVER_DATABASE_PASSWORD")


class SecretFileError(RuntimeError):
    """A ``VAR_FILE`` that cannot be used; the message names the variable and the fix."""


def load_secret_files() -> None:
    """Set each variable of ``SECRET_VARIABLES`` whose ``VAR_FILE`` is set from that file (one
    trailing newline dropped), before Prefect reads its settings; SecretFileError when the file
    cannot be read or ``VAR`` is set as well."""
    for var in SECRET_VARIABLES:
        path = os.environ.get(f"{var}_FILE")
        if not path:
            continue
        if var in os.environ:
            raise SecretFileError(f"{var} and {var}_FILE are both set; keep one (the file keeps the secret out of "
                                  "the environment listing)")
        try:
            value = Path(path).read_text(encoding="utf-8")
        except (OSError, UnicodeError) as exc:
            raise SecretFileError(f"{var}_FILE: cannot read {path} ({exc}); mount the secret there or unset "
                                  f"{var}_FILE") from None
        os.environ[var] = value.removesuffix("\n")


def dask_setup(worker: object) -> None:
    """Dask's preload hook (`dask worker --preload services.env`): a Dask worker's task runs read
    the Prefect client's secrets from files too."""
    load_secret_files()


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
    real server, not an ephemeral one. Secrets in files are read first (``load_secret_files``)."""
    load_secret_files()
    _quiet(quiet_logs)
    from prefect.settings import PREFECT_API_URL

    return PREFECT_API_URL.value() or None
