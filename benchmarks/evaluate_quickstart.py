"""Wall time of the evaluation stage on a finished quickstart run (`make demo` first).

Runs the evaluation's composition (``pipeline.flows.compose.evaluate_run``, every step in this
process) with the run config's evaluation section (held-out items, every
method, FLIP, OIDN, the stability suite, timing at the configured size; the model-size sweep as
configured) on the run's store and checkpoint, into a scratch directory, timing each phase
through the stage's progress events (preparation: the held-out render and the sweep's training).
Prints the headline markdown on stderr.

    .venv/bin/python benchmarks/evaluate_quickstart.py [--config configs/quickstart.yaml] [--model PT]
        [--methods '*' '!nfor'] [--no-stability]
Last stdout line: {"total_s", "phases_s", "methods", "items", "spps", "timing_size", "host", "report_json"}
"""
from __future__ import annotations

import argparse
import json
import os
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--config", default="configs/quickstart.yaml")
    ap.add_argument("--model", default=None, help="checkpoint (default: the run's)")
    ap.add_argument("--methods", nargs="+", default=None, help="method patterns (default: the config's)")
    ap.add_argument("--no-stability", action="store_true", help="main evaluation only")
    ap.add_argument("--out", default=None, help="report directory (default: a temporary one)")
    args = ap.parse_args()

    from pipeline.core import progress
    from pipeline.evaluate.stage import PHASES
    from pipeline.flows.compose import evaluate_run
    from pipeline.paths import RunPaths
    from pipeline.report.summary import headline_markdown
    from pipeline.train.loop import CHECKPOINT_NAME
    from schemas.io import load
    from schemas.report import EvaluationReport

    cfg = load(args.config)
    paths = RunPaths.of(cfg)
    model = args.model or os.path.join(paths.model_dir, CHECKPOINT_NAME)
    if not (os.path.isdir(paths.store) and os.path.isfile(model)):
        sys.exit(f"no finished run at {paths.root}: run `make demo` (or the pipeline with {args.config}) first")
    evaluation = cfg.evaluation
    if args.methods:
        evaluation = evaluation.model_copy(update={"methods": args.methods})
    if args.no_stability:
        stability = evaluation.stability.model_copy(update={"enabled": False})
        evaluation = evaluation.model_copy(update={"stability": stability})
    out = args.out or tempfile.mkdtemp(prefix="mcdp-eval-bench-")
    marks: list[float] = []

    def listener(stage: str, done: int, total: int) -> None:
        if stage == "evaluate":
            marks.append(time.perf_counter())

    progress.subscribe(listener)
    t0 = time.perf_counter()
    try:
        _, json_path = evaluate_run(paths.store, model, evaluation, out, cfg.training, paths.patches)
    finally:
        progress.unsubscribe(listener)
    total = time.perf_counter() - t0
    report = EvaluationReport.model_validate_json(Path(json_path).read_text())
    labels = ["held-out render, sweep training, loading", *PHASES]
    times = [t0, *marks]
    phases = {label: round(b - a, 2) for label, a, b in zip(labels, times, times[1:])}
    print(headline_markdown(report), file=sys.stderr)
    print(json.dumps({"total_s": round(total, 2), "phases_s": phases, "methods": len(report.methods),
                      "items": len(report.items), "spps": sorted({r.spp for r in report.results}),
                      "timing_size": [report.timing.width, report.timing.height], "host": report.host,
                      "report_json": json_path}))


if __name__ == "__main__":
    main()
