"""What every `mcdp` command shares: the stderr console, failing with an exit code, loading a
spec with the errors of `mcdp validate`. Messages carry user values (paths, spec values), so
they are printed as plain text: only the label is styled, nothing is read as rich markup."""
from __future__ import annotations

from pathlib import Path
from typing import NoReturn

import typer
from pydantic import BaseModel
from rich.console import Console
from rich.text import Text

err = Console(stderr=True)


def say(label: str, style: str, message: str) -> None:
    """Print ``label`` in ``style``, then ``message`` exactly as it is, to stderr."""
    err.print(Text.assemble((label, style), " ", message), highlight=False, soft_wrap=True)


def fail(message: str, code: int = 2) -> NoReturn:
    """Print ``message`` as an error and exit with ``code`` (2: invalid input)."""
    say("error:", "bold red", message)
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
