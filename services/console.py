"""What every `mcdp` command shares: the stderr console, failing with an exit code, loading a
spec with the errors of `mcdp validate`."""
from __future__ import annotations

from pathlib import Path
from typing import NoReturn

import typer
from pydantic import BaseModel
from rich.console import Console

err = Console(stderr=True)


def fail(message: str, code: int = 2) -> NoReturn:
    """Print ``message`` as an error and exit with ``code`` (2: invalid input)."""
    err.print(f"[bold red]error:[/] {message}", highlight=False)
    raise typer.Exit(code)


def load_spec(path: Path) -> BaseModel:
    """Load and validate a spec or config; exit 2 naming each bad field."""
    from schemas.io import SpecError, load

    try:
        return load(path)
    except SpecError as exc:
        fail(str(exc))


def load_run_config(path: Path, command: str):
    """Load ``path`` as a run config (``kind: run_config``); exit 2 otherwise."""
    from schemas.run import RunConfig

    cfg = load_spec(path)
    if not isinstance(cfg, RunConfig):
        fail(f"{path}: kind: `{command}` needs a run_config (got {cfg.kind})")
    return cfg
