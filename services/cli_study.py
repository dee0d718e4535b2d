"""`mcdp study loso|ablation|results`: the evidence of docs/results.md, from a multi-scene run
config (``configs/library.yaml``): leave-one-scene-out models, an ablation of the library model's
choices (two seeds each), and the page itself, written only from the JSONs kept in
docs/results/ (wired in by ``register``).

Human output goes to stderr; the last stdout line is one JSON object."""
from __future__ import annotations

import json
from pathlib import Path

import typer

from pipeline.paths import CONFIGS_DIR, REPO
from services.console import fail, load_run_config, say, show_progress

LIBRARY_CONFIG = CONFIGS_DIR / "library.yaml"
RESULTS_DIR = REPO / "docs" / "results"
#: The ablation's variants: name -> changes to the library training config (``patches``: to the
#: patch settings). 'base' is the library model's own choice.
ABLATION = {
    "base": {},
    "kernel-5": {"kernel_size": 5},
    "kernel-21": {"kernel_size": 21},
    "direct": {"reconstruction": "direct"},
    "blocks-body": {"backbone": "blocks", "blocks": 2, "channels": 32, "scales": 1},
    "l1-loss": {"loss": "l1"},
    "patch-32": {"patches": {"size": 32, "per_item": 32}},
}


def _study(kind: str, config: Path, steps: int, seeds: int) -> None:
    cfg = load_run_config(config, f"mcdp study {kind}")
    from pipeline.paths import RunPaths
    from services.env import configure_prefect

    paths = RunPaths.of(cfg)
    configure_prefect(paths.prefect_home)  # the composition lives with the flows (no server starts)
    from pipeline.evaluate.study import ablation, leave_one_out
    from pipeline.flows.compose import run_study
    from pipeline.store import DatasetStore, StoreError

    try:
        store = DatasetStore(paths.store)
    except StoreError as exc:
        fail(f"{exc}; render it first: mcdp run {config} --until dataset")
    training = cfg.training.model_copy(update={"steps": steps, "early_stopping_patience": None})
    runs = (leave_one_out(store, training, cfg.patches) if kind == "loso"
            else ablation(store, training, cfg.patches, ABLATION, seeds))
    out = paths.root / "study" / kind
    with show_progress():
        results = run_study(paths.store, runs, str(out), cfg.evaluation.trim)
    say("wrote", "green", f"{out / 'study.json'} ({len(results)} runs)")
    print(json.dumps({"study": str(out / "study.json"), "runs": len(results)}))


def register(app: typer.Typer) -> None:
    """Add the ``study`` command group to ``app``."""
    group = typer.Typer(help="Leave-one-scene-out and ablation studies, and the results page.", no_args_is_help=True)

    @group.command("loso")
    def loso(config: Path = typer.Argument(LIBRARY_CONFIG, help="multi-scene run config (its store must exist)"),
             steps: int = typer.Option(3000, "--steps", min=1, help="training steps of each model")) -> None:
        """Per trained scene, a model trained on every other scene (validated on theirs) and
        scored on that scene's test items: how the library generalises to a scene it never saw."""
        _study("loso", config, steps, 1)

    @group.command("ablation")
    def ablation_cmd(config: Path = typer.Argument(LIBRARY_CONFIG, help="multi-scene run config"),
                     steps: int = typer.Option(3000, "--steps", min=1, help="training steps of each model"),
                     seeds: int = typer.Option(2, "--seeds", min=1, help="training seeds per variant")) -> None:
        """The library model's choices one at a time (kernel size, kernel vs direct prediction,
        U-Net vs block body, loss, patch size), each with ``--seeds`` seeds, scored on the test
        items of every trained scene."""
        _study("ablation", config, steps, seeds)

    @group.command("results")
    def results(results_dir: Path = typer.Option(RESULTS_DIR, "--dir", help="the kept JSONs the page is written from"),
                out: Path = typer.Option(REPO / "docs" / "results.md", "--out", help="markdown page to write"),
                notes: Path | None = typer.Option(REPO / "docs" / "results-notes.md", "--notes",
                                                  help="markdown appended as written (what was tried; misses)"),
                report: Path | None = typer.Option(None, "--report", help="keep this library evaluation report"),
                quickstart: Path | None = typer.Option(None, "--quickstart", help="keep this `make demo` report"),
                loso: Path | None = typer.Option(None, "--loso", help="keep this study.json of `mcdp study loso`"),
                ablation: Path | None = typer.Option(None, "--ablation", help="keep this study.json of the ablation"),
                inference: Path | None = typer.Option(None, "--inference", help="keep this benchmarks/inference.py "
                                                                                 "output")) -> None:
        """Write docs/results.md from the JSONs kept in docs/results/ (nothing else is read: run
        it again to check the page); each of --report, --quickstart, --loso, --ablation,
        --inference first copies that file there (reports without their per-item rows)."""
        from pipeline.report.keep import keep_result

        given = {"library": report, "quickstart": quickstart, "loso": loso, "ablation": ablation,
                 "inference": inference}
        for role, path in given.items():
            if path is not None and not path.is_file():
                fail(f"--{'report' if role == 'library' else role}: no such file: {path}")
        if notes is not None and not notes.is_file():
            fail(f"--notes: no such file: {notes}")
        for role, path in given.items():
            if path is not None:
                say("kept", "green", keep_result(role, path, results_dir))
        from pipeline.report.results_page import write_results_page

        page = write_results_page(out, results_dir, notes.read_text() if notes else None)
        say("wrote", "green", page)
        print(json.dumps({"page": page}))

    app.add_typer(group, name="study")
