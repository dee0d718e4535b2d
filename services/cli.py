"""`mcdp`: validate specs, run the pipeline on the embedded default, inspect and export stores.

Human output goes to stderr; where scripts need it, the last stdout line is one JSON object.
"""
from __future__ import annotations

import importlib
import json
import sys
from pathlib import Path

import typer
from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeElapsedColumn
from rich.table import Table

from services.console import err, load_run_config
from services.console import fail as _fail
from services.console import load_spec as _load

app = typer.Typer(help="mc-denoise-pipeline: make denoiser training data, train and evaluate denoisers.",
                  no_args_is_help=True, add_completion=False)


@app.command()
def validate(file: Path = typer.Argument(..., help="perturbation space or run config (YAML/JSON)")) -> None:
    """Validate a spec; exit 0 when valid, 2 with the field and what is allowed when not."""
    model = _load(file)
    err.print(f"[green]ok[/]: {file} is a valid {model.kind}")
    print(json.dumps({"file": str(file), "kind": model.kind, "valid": True}))


@app.command()
def run(config: Path = typer.Argument(..., help="run config (kind: run_config), e.g. configs/quickstart.yaml")) -> None:
    """Run the whole pipeline (dataset -> patches -> train -> evaluate) through Prefect on the
    embedded default (local ephemeral server, SQLite under WORK_DIR/.prefect)."""
    cfg = load_run_config(config, "mcdp run")
    from pipeline.paths import RunPaths
    from services.env import configure_prefect

    configure_prefect(RunPaths.of(cfg).prefect_home)
    from pipeline.core import progress
    from pipeline.flows.pipeline import run_pipeline

    with Progress(TextColumn("{task.description:<10}"), BarColumn(), MofNCompleteColumn(),
                  TimeElapsedColumn(), console=err) as bars:
        tasks: dict[str, int] = {}

        def on_event(stage: str, done: int, total: int) -> None:
            if stage not in tasks:
                tasks[stage] = bars.add_task(stage, total=total)
            bars.update(tasks[stage], completed=done, total=total)

        progress.subscribe(on_event)
        try:
            outputs = run_pipeline(cfg)
        finally:
            progress.unsubscribe(on_event)
    err.print(f"[green]done[/]: report at {outputs['report_html']}")
    print(json.dumps(outputs))


@app.command()
def evaluate(config: Path = typer.Argument(..., help="run config (kind: run_config); its evaluation section"),
             model: Path | None = typer.Option(None, "--model", help="checkpoint (default: the run's model.pt)"),
             store: Path | None = typer.Option(None, "--store", help="dataset store (default: the run's)"),
             out: Path | None = typer.Option(None, "--out",
                                             help="report directory (default: the run's report/)")) -> None:
    """Evaluate every selected method (noisy, baselines, NFOR, OIDN, models) on the store's
    held-out items through Prefect on the embedded default: HTML + JSON report."""
    cfg = load_run_config(config, "mcdp evaluate")
    from pipeline.paths import RunPaths
    from services.env import configure_prefect

    for path, option in ((model, "--model"), (store, "--store")):
        if path is not None and not path.exists():
            _fail(f"{option}: no such path {path}")
    configure_prefect(RunPaths.of(cfg).prefect_home)
    from pipeline.flows.evaluation import evaluate_model

    outputs = evaluate_model(cfg, model_path=str(model) if model else None, store_path=str(store) if store else None,
                             out_dir=str(out) if out else None)
    err.print(f"[green]done[/]: report at {outputs['report_html']}")
    print(json.dumps(outputs))


@app.command()
def inspect(store: Path = typer.Argument(..., help="dataset store (dataset.zarr)"),
            items: bool = typer.Option(False, "--items", help="also list every item")) -> None:
    """Show a store's items by scene and split (complete of planned, pruning attempts and
    rejections by reason, render time and the references' share of it), its spp ladder,
    buffers and non-finite counts."""
    from pipeline.dataset.plan import planned_count
    from pipeline.dataset.summary import summarize
    from pipeline.store import DatasetStore, StoreError, buffer_names

    try:
        ds = DatasetStore(str(store))
    except StoreError as exc:
        _fail(str(exc))
    attrs = ds.attrs
    err.print(f"[bold]{store}[/]  scenes={attrs.get('scenes')}  resolution={attrs.get('resolution')}  "
              f"ladder (spp per half)={attrs.get('ladder')}  variant={attrs.get('variant')}")
    err.print(f"buffers per half: {', '.join(buffer_names())}; reference/color")
    groups = summarize(ds)
    table = Table("scene", "split", "complete", "attempts", "rejections", "non-finite", "render s", "reference share")
    for g in groups:
        rejected = ", ".join(f"{k} {v}" for k, v in g.rejections.most_common()) or "-"
        table.add_row(g.scene, g.split, f"{g.complete}/{g.planned}", str(g.attempts), rejected, str(g.nonfinite),
                      f"{g.ladder_s + g.reference_s:.1f}", f"{g.reference_share:.0%}")
    err.print(table)
    if items:
        listing = Table("item", "scene", "split", "status", "attempts", "reference", "non-finite", "render s")
        for i in ds.item_indices():
            a = ds.item_attrs(i) or {}
            ref, t = a.get("reference") or {}, a.get("timings_s") or {}
            listing.add_row(str(i), str(a.get("scene", "?")), str(a.get("split", "?")), a.get("status", "incomplete"),
                            str((a.get("pruning") or {}).get("attempts", "-")),
                            f"{ref.get('kind', '-')} @ {ref.get('spp', '-')}",
                            str(sum((a.get("nonfinite") or {}).values())), f"{sum(t.values()):.2f}" if t else "-")
        err.print(listing)
    print(json.dumps({"store": str(store), "items": len(ds.item_indices()), "complete": sum(g.complete for g in groups),
                      "planned": planned_count(attrs), "nonfinite": sum(g.nonfinite for g in groups),
                      "ladder": attrs.get("ladder"), "groups": [g.to_dict() for g in groups]}))


@app.command()
def export(store: Path = typer.Argument(..., help="dataset store"),
           item: int = typer.Option(..., "--item", help="item index"),
           out: Path = typer.Option(..., "--out", help="output directory for .exr files")) -> None:
    """Write an item's buffers (every spp, both halves, full estimates, reference) as
    multi-layer EXR files (channel names: docs/exr-channels.md)."""
    from pipeline.export.exr import write_item_exr
    from pipeline.store import DatasetStore, StoreError

    try:
        it = DatasetStore(str(store)).read_item(item)
    except StoreError as exc:
        _fail(str(exc))
    files = write_item_exr(it, str(out))
    err.print(f"[green]wrote[/] {len(files)} EXR files to {out}")
    print(json.dumps({"files": files}))


#: Modules that add their commands through ``register(app)``.
COMMAND_MODULES = ("services.cli_service", "services.cli_references", "services.cli_denoise", "services.cli_scene")


def _register_commands() -> None:
    for name in COMMAND_MODULES:
        importlib.import_module(name).register(app)


_register_commands()


def main() -> None:  # pragma: no cover - console entry point
    app()


if __name__ == "__main__":  # pragma: no cover
    sys.exit(app())
