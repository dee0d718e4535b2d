"""docs/results.md: the library models' evidence as markdown tables, written only from the JSON
files kept in one directory (``docs/results/``: ``keep.RESULT_FILES``), so anyone can regenerate and
check it (``mcdp study results``); the page names no path of the machine that made them.

"Best OIDN" is, per scene and spp, the stock OIDN mode of the lowest relMSE (the paired
comparison's reference: ``schemas.report.PairedComparison``). A value worse than the noisy input
in its cell carries ``FAILED`` and is listed under Failures; a cell whose reference floor is
above 10% of the best method's floor-corrected error is "at floor" and decides no target.
"""
from __future__ import annotations

import json
import re
from pathlib import Path

from pipeline.core import atomic
from pipeline.report.keep import RESULT_FILES
from pipeline.report.results_tables import (
    ALBEDO_NORMAL,
    FULL,
    Rows,
    fine_tune_table,
    fine_tunes,
    scene_table,
    speed_lines,
    targets_table,
)
from pipeline.report.study_tables import ablation_table, study_table
from schemas.report import EvaluationReport

#: An absolute path (a machine's), as JSON values may hold one.
_ABSOLUTE = re.compile(r"(?<![\w.])/(?:[\w.+-]+/)+([\w.+-]+)")


def plain(text: str) -> str:
    """``text`` with every absolute path cut to its file name (no machine's paths on the page)."""
    return _ABSOLUTE.sub(lambda m: m.group(1), text)


def _report(path: Path) -> EvaluationReport:
    return EvaluationReport.model_validate_json(path.read_text())


def _evaluation(report: EvaluationReport, title: str, name: str) -> list[str]:
    """A report's sections: targets (library only), failures, every scene's table, speed."""
    rows = Rows(report)
    models = [m for m in (*fine_tunes(report), FULL, ALBEDO_NORMAL) if m in report.models] or list(report.models) \
        or ["kpcn"]
    held = sorted({i.scene for i in report.items if i.held_out})
    scenes = sorted({i.scene for i in report.items if not i.held_out})
    lines = [f"## {title}", "", f"From `docs/results/{name}`. Host: {plain(report.host or 'unknown')}; renders "
             f"{report.variant}.", ""]
    if name == RESULT_FILES["library"]:
        lines += ["### Targets", "", *targets_table(rows, scenes, held), ""]
    pairs = fine_tunes(report)
    if pairs:
        pooled_scenes = scenes + (["all"] if len(scenes) > 1 else []) + held
        lines += ["### OIDN fine-tuned against stock OIDN (the same network, inputs and speed)", "",
                  "relMSE of each fine-tune over its stock network's on the same items (floor-corrected in "
                  "brackets); below 1.00 the fine-tune is better. Held-out scenes were never trained on.", "",
                  *fine_tune_table(rows, pooled_scenes, pairs), ""]
    lines += ["### Failures", "", *([f"- {plain(f)}" for f in report.failures] or ["none"]), ""]
    pooled = ["all"] if len(scenes) > 1 else []
    for scene in scenes + pooled:
        label = "every test scene pooled" if scene == "all" else "test items"
        lines += [f"### {scene} ({label})", "", *scene_table(rows, scene, models), ""]
    for scene in held:
        lines += [f"### {scene}: held out, never trained on", "", *scene_table(rows, scene, models, held_out=True), ""]
    return lines + ["### Speed", "", *speed_lines(report, models[0]), ""]


def results_markdown(results_dir: str | Path, notes: str | None = None) -> str:
    """The page from the files of ``results_dir`` (``RESULT_FILES``); ``notes``: markdown
    appended as it is."""
    d = Path(results_dir)
    have = {role: d / name for role, name in RESULT_FILES.items() if (d / name).is_file()}
    lines = ["# Results: the library models", "",
             "Written by `mcdp study results` from the JSON files in `docs/results/` (kept in the repository; run it "
             "again to check this page). relMSE: mean over a scene's test items (0.1% trimmed per image) against "
             "path-traced references; in brackets the floor-corrected relMSE (the reference's own error, estimated "
             "from independent halves, taken out). Ratios to the best stock OIDN mode carry a paired bootstrap 95% "
             "interval over items and tiles; a win or loss is called only where the interval of the difference "
             "excludes 0. `FAILED`: worse than the noisy input. `at floor`: the reference's error is above 10% of "
             "the best method's; no call.", ""]
    if "library" not in have:
        lines += ["The library evaluation (`mcdp evaluate configs/library.yaml`, 8 test items per library scene and "
                  "4 of the held-out scene) is not in `docs/results/`: keep it with `mcdp study results --report "
                  "runs/library/report/report.json`.", ""]
    for role, title in (("library", "Library evaluation (configs/library.yaml)"),
                        ("quickstart", "`make demo`: OIDN's network fine-tuned on the quickstart scene")):
        if role in have:
            lines += _evaluation(_report(have[role]), title, have[role].name)
    library = Rows(_report(have["library"])) if "library" in have else None
    if "loso" in have:
        lines += study_table(json.loads(have["loso"].read_text()), library)
    if "ablation" in have:
        lines += ablation_table(json.loads(have["ablation"].read_text()))
    if "inference" in have:
        bench = json.loads(have["inference"].read_text().strip().splitlines()[-1])
        lines += ["## Inference benchmark", "", "`benchmarks/inference.py` (side by side in one run): "
                  + ", ".join(f"{k} {plain(str(v))}" for k, v in bench.items()), ""]
    if notes:
        lines += [notes.strip(), ""]
    return "\n".join(lines) + "\n"


def write_results_page(out: str | Path, results_dir: str | Path, notes: str | None = None) -> str:
    """Write ``results_markdown`` to ``out``; returns its path."""
    atomic.write_text(out, results_markdown(results_dir, notes))
    return str(out)
