"""The studies' sections of docs/results.md: leave-one-scene-out beside the library model and
its bars, and the ablation's variants (mean over seeds, half the seeds' range), from the study
JSONs of ``pipeline.evaluate.study``."""
from __future__ import annotations

from collections import defaultdict

import numpy as np

from pipeline.report.results_tables import FULL, Rows
from schemas.report import ResultRow

STUDY_SPPS = (4, 16, 64)


def _fmt(v: float | None) -> str:
    return "-" if v is None else f"{v:.2e}"


def _relmse(row: ResultRow | None) -> float | None:
    return None if row is None else row.relmse


def _ratio(a: float | None, b: float | None) -> str:
    return "-" if a is None or b is None or b == 0 else f"{a / b:.2f}"


def study_table(study: list[dict], rows: Rows | None) -> list[str]:
    """LOSO: one row per left-out scene and spp, beside the library model and the bars."""
    steps = sorted({r["steps"] for r in study})
    lines = ["## Leave one scene out", "", f"Each model trained on four library scenes ({steps} steps, validated on "
             "those scenes only) and scored on the fifth scene's test items.", "",
             "| scene left out | spp | trained on the other scenes | library-full (all scenes) | best OIDN | NFOR | "
             "LOSO / OIDN |", "|---|---:|---:|---:|---:|---:|---:|"]
    for r in study:
        (scene,) = r["test_scenes"]
        for spp in STUDY_SPPS:
            ours = r["relmse"].get(scene, {}).get(str(spp))
            full = _relmse(rows.get(FULL, scene, spp)) if rows else None
            oidn = _relmse(rows.best_oidn(scene, spp)) if rows else None
            nfor = _relmse(rows.get("nfor", scene, spp)) if rows else None
            lines.append(f"| {scene} | {spp} | {_fmt(ours)} | {_fmt(full)} | {_fmt(oidn)} | {_fmt(nfor)} | "
                         f"{_ratio(ours, oidn)} |")
    return lines + [""]


def ablation_table(study: list[dict]) -> list[str]:
    """Per variant: mean over seeds of the mean over scenes, +- half the seeds' range, and the
    ratio to 'base'."""
    per: dict[str, dict[int, list[float]]] = defaultdict(lambda: defaultdict(list))
    for r in study:
        for spp in STUDY_SPPS:
            values = [by[str(spp)] for by in r["relmse"].values() if str(spp) in by]
            if values:
                per[r["variant"]][spp].append(float(np.mean(values)))
    base = {spp: float(np.mean(v)) for spp, v in per.get("base", {}).items()}
    steps, seeds = sorted({r["steps"] for r in study}), len({r["seed"] for r in study})
    head = ["variant", *(f"{s} spp" for s in STUDY_SPPS), *(f"/ base at {s}" for s in STUDY_SPPS)]
    lines = ["## Ablation", "", f"The library model's choices, one at a time, {seeds} seeds each ({steps} steps; "
             "relMSE: mean over seeds of the mean over the library scenes' test items, ± half the seeds' range).", "",
             "| " + " | ".join(head) + " |", "|---|" + "---:|" * (2 * len(STUDY_SPPS))]
    for variant, by in per.items():
        cells = [f"{np.mean(by[s]):.2e} ± {(max(by[s]) - min(by[s])) / 2:.1e}" if by.get(s) else "-"
                 for s in STUDY_SPPS]
        ratios = [_ratio(float(np.mean(by[s])), base.get(s)) if by.get(s) else "-" for s in STUDY_SPPS]
        lines.append(f"| {variant} | " + " | ".join(cells + ratios) + " |")
    return lines + [""]
