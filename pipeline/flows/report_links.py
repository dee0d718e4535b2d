"""Links to reports as the Prefect UI's user reaches them: a file under the root that `mcdp serve
--http-port` serves (``MCDP_REPORTS_ROOT``) becomes a URL under ``MCDP_REPORTS_URL``; without
them (local runs) a link is the file's path. ``publish_link`` puts one on the current run."""
from __future__ import annotations

import os
from pathlib import Path
from urllib.parse import quote

from prefect.artifacts import create_link_artifact

REPORTS_URL_ENV = "MCDP_REPORTS_URL"
REPORTS_ROOT_ENV = "MCDP_REPORTS_ROOT"


def report_link(path: str) -> str:
    """The URL of ``path`` on the report server when it lies under the served root, else the path."""
    base, root = os.environ.get(REPORTS_URL_ENV), os.environ.get(REPORTS_ROOT_ENV)
    if not base or not root:
        return path
    try:
        relative = Path(path).resolve().relative_to(Path(root).resolve())
    except ValueError:
        return path
    return f"{base.rstrip('/')}/{quote(relative.as_posix())}"


def publish_link(report_html: str) -> None:
    """A link artifact ``evaluation-report`` to the HTML report, on the current flow run."""
    create_link_artifact(report_link(report_html), link_text=Path(report_html).name, key="evaluation-report",
                         description="the evaluation report (HTML)")
