"""What every `mcdp` command shares: the stderr console, failing with an exit code, loading a
spec with the errors of `mcdp validate`, progress output and tables that are never cut. Messages
carry user values (paths, spec values), so they are printed as plain text: only the label is
styled, nothing is read as rich markup."""
from __future__ import annotations

import os
import threading
import time
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import NoReturn

import typer
from pydantic import BaseModel
from rich.console import Console
from rich.measure import Measurement
from rich.progress import BarColumn, MofNCompleteColumn, Progress, TaskID, TextColumn, TimeElapsedColumn
from rich.table import Table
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


def scene_problems(model: BaseModel) -> list[str]:
    """``field: problem`` for each scene of a space (or of a run config's dataset spaces) that
    cannot be read here: not a built-in scene, or a USD file that is missing, not a regular file
    or outside its scene root (checked without opening it)."""
    from pipeline.scenes.errors import SceneError
    from pipeline.scenes.reference import check_scene_reference
    from schemas.run import RunConfig
    from schemas.spec import PerturbationSpace

    spaces = [("", model)] if isinstance(model, PerturbationSpace) else []
    if isinstance(model, RunConfig):
        spaces = [(f"dataset.spaces.{n}.space: ", e.space) for n, e in enumerate(model.dataset.spaces)
                  if isinstance(e.space, PerturbationSpace)]
    problems = []
    for field, space in spaces:
        try:
            check_scene_reference(space.scene, space.scene_root)
        except SceneError as exc:
            problems.append(f"{field}scene: {exc}")
    return problems


def load_run_config(path: Path, command: str):
    """Load ``path`` as a run config (``kind: run_config``) whose scenes can be read here; exit 2
    otherwise."""
    from schemas.run import RunConfig

    cfg = load_spec(path)
    if not isinstance(cfg, RunConfig):
        fail(f"{path}: kind: `{command}` needs a run_config (got {cfg.kind})")
    from services.run_checks import method_errors

    problems = scene_problems(cfg) + method_errors(cfg)
    if problems:
        fail("\n".join(f"{path}: {p}" for p in problems))
    return cfg


def print_table(table: Table) -> None:
    """Print ``table`` to stderr whole, never cut: piped output gets the table's natural width
    (rich would fit it into 80 columns with ellipses); on a terminal too narrow for it, cells wrap."""
    if err.is_terminal:
        for column in table.columns:
            column.overflow = "fold"
        err.print(table)
        return
    natural = Measurement.get(err, err.options.update(width=10**4), table).maximum
    before = err.width
    err.width = max(before, natural)
    try:
        err.print(table)
    finally:
        err.width = before


#: Longest silence of a moving stage in plain progress output.
PLAIN_INTERVAL_S = 10.0


class PlainProgress:
    """Progress events as plain stderr lines ``stage done/total elapsed`` (for logs and pipes):
    each stage's first and last step, every step that crosses a tenth of its total, and otherwise
    one line at least every ``PLAIN_INTERVAL_S`` seconds while it moves."""

    def __init__(self) -> None:
        self.start = time.monotonic()
        self._last: dict[str, tuple[int, float]] = {}
        self._lock = threading.Lock()

    def __call__(self, stage: str, done: int, total: int) -> None:
        now = time.monotonic()
        with self._lock:
            last = self._last.get(stage)
            tenth = last is not None and total > 0 and done * 10 // total != last[0] * 10 // total
            if last is None or done >= total or tenth or now - last[1] >= PLAIN_INTERVAL_S:
                self._last[stage] = (done, now)
                err.print(f"{stage} {done}/{total} {now - self.start:.1f}s", highlight=False, soft_wrap=True)


@contextmanager
def show_progress(local_prefect: bool = False) -> Iterator[None]:
    """Progress events (``pipeline.core.progress``) on stderr while the block runs: rich bars on
    a terminal, ``PlainProgress`` lines otherwise. ``local_prefect``: Prefect's console records of
    input errors are left out (the command reports them in one line), and it first says that the
    local Prefect server is starting (unless ``PREFECT_API_URL`` points at one), which takes a while."""
    from pipeline.core import progress

    if local_prefect:
        from services.errors import hide_reported_errors

        hide_reported_errors()  # the command prints them in one line
    if local_prefect and not os.environ.get("PREFECT_API_URL"):
        say("starting", "cyan", "the local Prefect server (SQLite under WORK_DIR/.prefect; up to a minute)...")
    if not err.is_terminal:
        with progress.subscribed(PlainProgress()):
            yield
        return
    with Progress(TextColumn("{task.description:<10}"), BarColumn(), MofNCompleteColumn(), TimeElapsedColumn(),
                  console=err) as bars:
        tasks: dict[str, TaskID] = {}

        def on_event(stage: str, done: int, total: int) -> None:
            if stage not in tasks:
                tasks[stage] = bars.add_task(stage, total=total)
            bars.update(tasks[stage], completed=done, total=total)

        with progress.subscribed(on_event):
            yield
