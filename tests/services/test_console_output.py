"""Output without a terminal (logs, pipes): progress as plain lines, tables never cut."""
from rich.table import Table

from pipeline.core import progress
from services.console import PlainProgress, print_table, show_progress


def test_piped_progress_is_plain_lines_per_step(capsys, monkeypatch):
    monkeypatch.delenv("PREFECT_API_URL", raising=False)
    with show_progress(local_prefect=True):
        for done in range(9):
            progress.emit("render", done, 8)
        for step in range(0, 2001):
            progress.emit("train", step, 2000)
    progress.emit("render", 8, 8)  # after the block: nobody listens
    lines = capsys.readouterr().err.splitlines()
    assert lines[0].startswith("starting the local Prefect server")
    render = [line for line in lines if line.startswith("render ")]
    assert [line.split()[1] for line in render] == [f"{d}/8" for d in range(9)]  # every item is an eighth
    train = [line.split()[1] for line in lines if line.startswith("train ")]
    assert train[0] == "0/2000" and train[-1] == "2000/2000" and len(train) == 11  # first, each tenth
    assert all(line.split()[2].endswith("s") for line in render)


def test_plain_progress_speaks_at_least_every_interval(capsys, monkeypatch):
    clock = iter([0.0, 0.0, 1.0, 11.5, 12.0])
    monkeypatch.setattr("services.console.time.monotonic", lambda: next(clock))
    lines = PlainProgress()
    for step in (1, 2, 3, 4):
        lines("train", step, 1000)
    assert [line.split()[1] for line in capsys.readouterr().err.splitlines()] == ["1/1000", "3/1000"]


def test_wide_tables_are_printed_whole_when_piped(capsys):
    table = Table(*[f"column-{i}" for i in range(12)])
    table.add_row(*[f"value-number-{i}-long" for i in range(12)])
    print_table(table)
    out = capsys.readouterr().err
    assert "value-number-11-long" in out and "column-11" in out and "…" not in out
