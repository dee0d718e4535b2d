"""`mcdp`: validate specs, run the pipeline on the embedded default, inspect and export stores.

Human output goes to stderr; where scripts need it, the last stdout line is one JSON object.
"""
from __future__ import annotations

import importlib
import json
import sys
from pathlib import Path

import click
import typer
from rich.table import Table
from rich.text import Text
from typer.core import TyperGroup

from pipeline.core.threads import configure_openmp
from services.console import err, load_run_config, print_table, say, scene_problems, show_progress
from services.console import fail as _fail
from services.console import load_spec as _load

configure_openmp()  # before any command imports torch: OpenMP threads sleep when idle; workers inherit it


class _Commands(TyperGroup):
    """Server, network and auth failures of any command end in one line and exit 5
    (``services.errors``); bad input and unwritable targets that a command did not report
    itself end in one line and exit 2 (``pipeline.core.errors``); ``mcdp --debug`` shows the
    traceback instead."""

    def invoke(self, ctx: click.Context):
        try:
            return super().invoke(ctx)
        except Exception as exc:
            from pipeline.core.errors import input_error_line
            from services.errors import EXIT_SERVER, describe

            if (ctx.obj or {}).get("debug"):
                raise
            line = describe(exc)
            if line is not None:
                _fail(line, EXIT_SERVER)
            line = input_error_line(exc)
            if line is None:
                raise
            _fail(line)


app = typer.Typer(help="mc-denoise-pipeline: make denoiser training data, train and evaluate denoisers.",
                  no_args_is_help=True, add_completion=False, cls=_Commands)


@app.callback()
def _options(ctx: typer.Context,
             debug: bool = typer.Option(False, "--debug", help="show tracebacks of server, network and input "
                                        "errors")) -> None:
    ctx.obj = {"debug": debug}


@app.command()
def validate(file: Path = typer.Argument(..., help="perturbation space or run config (YAML/JSON)"),
             served: bool = typer.Option(False, "--served", help="also check the scenes as `mcdp serve` does: "
                                         "built-in, or under a --scene-root"),
             scene_root: list[Path] = typer.Option([], "--scene-root", help="scene root of the server (repeat; "
                                                   "implies --served)"),
             deep: bool = typer.Option(False, "--deep", help="also open each space's scene: slots, prims and "
                                       "lights exist, hotspots and camera boxes lie near its bounds")) -> None:
    """Validate a spec; exit 0 when valid, 2 with the field and what is allowed when not. Each
    space's scene must be a built-in scene or a USD file here, inside its scene root. A run
    config's method patterns are matched against the registered methods and every path it names
    is checked, saying where relative paths resolve (no model or scene is loaded)."""
    model = _load(file)
    if served or scene_root:
        from services.scene_roots import scene_problems as served_problems

        problems = served_problems(model, scene_root)
    else:  # the scenes are read here: each must exist, be a scene file and lie inside its root
        problems = scene_problems(model)
    if problems:
        _fail("\n".join(f"{file}: {p}" for p in problems))
    from schemas.run import RunConfig

    if isinstance(model, RunConfig):  # methods, paths and held-out scenes, before any work
        from services.run_checks import check_run_config

        findings = check_run_config(model, file)
        for note in findings.notes:
            say("note:", "cyan", note)
        if findings.errors:
            _fail("\n".join(f"{file}: {e}" for e in findings.errors))
    if deep:
        from services.cli_scene import deep_problems

        problems = deep_problems(model)
        if problems:
            _fail("\n".join(f"{file}: {p}" for p in problems))
    say("ok:", "green", f"{file} is a valid {model.kind}")
    print(json.dumps({"file": str(file), "kind": model.kind, "valid": True}))


@app.command()
def run(config: Path = typer.Argument(..., help="run config (kind: run_config), e.g. configs/quickstart.yaml"),
        until: str = typer.Option("evaluate", "--until", help="last stage to run: dataset, patches, train or evaluate"),
        workers: int | None = typer.Option(None, "--workers", min=1,
                                           help="local render processes (default 1: renders on every core)")) -> None:
    """Run the pipeline (dataset -> patches -> train -> evaluate, or up to --until) through
    Prefect on the embedded default (local ephemeral server, SQLite under WORK_DIR/.prefect)."""
    stages = ("dataset", "patches", "train", "evaluate")
    if until not in stages:
        _fail(f"--until: must be one of {', '.join(stages)} (got {until!r})")
    cfg = load_run_config(config, "mcdp run")
    from pipeline.paths import RunPaths
    from services.env import configure_prefect

    configure_prefect(RunPaths.of(cfg).prefect_home)
    from pipeline.flows.pipeline import run_pipeline

    with show_progress(local_prefect=True):
        outputs = run_pipeline(cfg, until=until, workers=workers)
    if "model" in outputs:
        _warn_if_stopped_early(outputs["model"])
    err.print(f"[green]done[/]: {outputs.get('report_html') or outputs[list(outputs)[-1]]}")
    print(json.dumps(outputs))


def _warn_if_stopped_early(model: str) -> None:
    """A warning when training ended before its planned steps (time budget, early stopping)."""
    from pipeline.train.checkpoint import read_checkpoint

    extra = read_checkpoint(model).get("extra", {})
    stopped = extra.get("stopped_by")
    if stopped and stopped != "steps":
        err.print(f"[yellow]warning[/]: training stopped by {stopped.replace('_', ' ')} after "
                  f"{extra.get('steps')} of {extra.get('steps_planned')} steps; the model is the best validated "
                  "one so far")


@app.command()
def evaluate(config: Path = typer.Argument(..., help="run config (kind: run_config); its evaluation section"),
             model: Path | None = typer.Option(None, "--model", help="checkpoint (default: the run's model.pt)"),
             store: Path | None = typer.Option(None, "--store", help="dataset store (default: the run's)"),
             out: Path | None = typer.Option(None, "--out",
                                             help="report directory (default: the run's report/)")) -> None:
    """Evaluate every selected method (noisy, baselines, NFOR, OIDN, models) on the store's
    held-out items through Prefect on the embedded default: HTML + JSON report. Without
    --store the run's store is used, its missing validation and test items rendered first."""
    cfg = load_run_config(config, "mcdp evaluate")
    from pipeline.paths import RunPaths
    from services.env import configure_prefect

    for path, option in ((model, "--model"), (store, "--store")):
        if path is not None and not path.exists():
            _fail(f"{option}: no such path {path}")
    configure_prefect(RunPaths.of(cfg).prefect_home)
    from pipeline.flows.dataset import generate_dataset
    from pipeline.flows.evaluation import evaluate_model
    from schemas.run import EVALUATION_SPLITS

    with show_progress(local_prefect=True):
        if store is None:
            generate_dataset(cfg, splits=list(EVALUATION_SPLITS))
        outputs = evaluate_model(cfg, model_path=str(model) if model else None,
                                 store_path=str(store) if store else None, out_dir=str(out) if out else None)
    say("done:", "green", f"report at {outputs['report_html']}")
    print(json.dumps(outputs))


@app.command()
def inspect(store: Path = typer.Argument(..., help="dataset store (dataset.zarr)"),
            items: bool = typer.Option(False, "--items", help="also list every item"),
            verify: bool = typer.Option(False, "--verify", help="read every complete item and check it against "
                                        "its checksums; exit 1 when any item or the store fails")) -> None:
    """Show a store's items by scene and split (complete of planned, pruning attempts and
    rejections by reason, render time and the references' share of it), its spp ladder,
    buffers and non-finite counts."""
    from pipeline.dataset.plan import planned_count
    from pipeline.dataset.summary import summarize
    from pipeline.store import DatasetStore, StoreError, buffer_names
    from pipeline.store.layout import ABSENT, INCOMPLETE

    try:
        ds = DatasetStore(str(store))
    except StoreError as exc:
        _fail(str(exc))
    attrs = ds.attrs
    say(str(store), "bold", f" scenes={attrs.get('scenes')}  resolution={attrs.get('resolution')}  "
        f"ladder (spp per half)={attrs.get('ladder')}  variant={attrs.get('variant')}")
    err.print(f"buffers per half: {', '.join(buffer_names())}; reference/color")
    groups = summarize(ds)
    table = Table("scene", "split", "complete", "attempts", "rejections", "non-finite", "render s", "reference share")
    for g in groups:
        rejected = ", ".join(f"{k} {v}" for k, v in g.rejections.most_common()) or "-"
        table.add_row(Text(g.scene), Text(g.split), f"{g.complete}/{g.planned}", str(g.attempts), Text(rejected),
                      str(g.nonfinite),
                      f"{g.ladder_s + g.reference_s:.1f}", f"{g.reference_share:.0%}")
    print_table(table)
    bad = ds.bad_items() if verify else {}
    problems = ds.store_problems() if verify else []
    if items:
        listing = Table("item", "scene", "split", "status", "attempts", "reference", "non-finite", "render s")
        for i in ds.item_indices():
            problem = bad.get(i) or ds.verify_item(i, deep=False)
            if problem is not None:
                status = "incomplete" if problem in (ABSENT, INCOMPLETE) else f"bad: {problem}"
                listing.add_row(str(i), "-", "-", Text(status), "-", "-", "-", "-")
                continue
            a = ds.item_attrs(i)
            ref, t = a.get("reference") or {}, a.get("timings_s") or {}
            listing.add_row(str(i), Text(str(a.get("scene", "?"))), a["split"], a["status"],
                            str((a.get("pruning") or {}).get("attempts", "-")),
                            Text(f"{ref.get('kind', '-')} @ {ref.get('spp', '-')}"),
                            str(sum((a.get("nonfinite") or {}).values())), f"{sum(t.values()):.2f}" if t else "-")
        print_table(listing)
    for i, reason in bad.items():
        say(f"item {i} fails verification:", "bold red", f"{reason} (a re-run of the dataset re-renders it)")
    for problem in problems:
        say("store:", "bold red", f"{problem} (a re-run of the dataset repairs it)")
    if verify and ds.stray_entries():
        say("note:", "yellow", f"entries under items/ that are not items, ignored: {', '.join(ds.stray_entries())}")
    if verify:
        ok = not (bad or problems)
        say("verified:" if ok else "verification failed:", "green" if ok else "bold red",
            f"{len(ds.complete_items())} complete items checked, {len(bad)} bad")
    print(json.dumps({"store": str(store), "items": len(ds.item_indices()), "complete": sum(g.complete for g in groups),
                      "planned": planned_count(attrs), "nonfinite": sum(g.nonfinite for g in groups),
                      "ladder": attrs.get("ladder"), "groups": [g.to_dict() for g in groups],
                      **({"bad": {str(i): r for i, r in bad.items()}, "store_problems": problems} if verify else {})}))
    if bad or problems:
        raise typer.Exit(1)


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
    say("wrote", "green", f"{len(files)} EXR files to {out}")
    print(json.dumps({"files": files}))


#: Modules that add their commands through ``register(app)``.
COMMAND_MODULES = ("services.cli_service", "services.cli_references", "services.cli_denoise", "services.cli_scene",
                   "services.cli_models", "services.cli_study")


def _register_commands() -> None:
    for name in COMMAND_MODULES:
        importlib.import_module(name).register(app)


_register_commands()


def main() -> None:  # pragma: no cover - console entry point
    app()


if __name__ == "__main__":  # pragma: no cover
    sys.exit(app())
