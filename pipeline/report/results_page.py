"""docs/results.md: the library models' evidence as markdown tables, written from an evaluation
report (``schemas.report.EvaluationReport``) and the study JSONs of ``pipeline.evaluate.study``.

Every number on the page comes from those files; the page names the commands that made them.
"Best OIDN" is, per scene and spp, the lowest relMSE of any OIDN high-quality mode (colour only,
albedo + normal, prefiltered auxiliaries): the bar the library models are held to.
"""
from __future__ import annotations

import datetime as dt
import json
from collections import defaultdict

import numpy as np

from pipeline.core import atomic
from schemas.report import EvaluationReport, ResultRow

FULL, ALBEDO_NORMAL = "library-full", "library-albedo-normal"
TARGET_SPPS = (4, 8, 16, 32, 64)


def _fmt(v: float | None) -> str:
    return "-" if v is None else f"{v:.2e}"


def _ratio(a: float | None, b: float | None) -> str:
    return "-" if a is None or b is None or b == 0 else f"{a / b:.2f}"


class _Rows:
    """relMSE lookup (method, scene, spp) of a report's rows, with the best OIDN-high mode."""

    def __init__(self, report: EvaluationReport):
        self.by: dict[tuple[str, str, int], ResultRow] = {(r.method, r.scene, r.spp): r for r in report.results}
        self.same = {m.name: [m.name, *m.same_as] for m in report.methods}
        self.spps = sorted({r.spp for r in report.results})

    def get(self, method: str, scene: str, spp: int) -> float | None:
        row = self.by.get((method, scene, spp))
        return None if row is None else row.relmse

    def best_oidn(self, scene: str, spp: int) -> tuple[float | None, str]:
        found = [(r.relmse, m) for (m, s, p), r in self.by.items()
                 if s == scene and p == spp and any(n.startswith("oidn-high") for n in self.same.get(m, [m]))]
        return min(found) if found else (None, "-")

    def floor(self, scene: str, spp: int) -> float | None:
        rows = [r for (_, s, p), r in self.by.items() if s == scene and p == spp]
        return rows[0].noise_floor if rows else None


def _scene_table(rows: _Rows, scene: str, models: list[str]) -> list[str]:
    head = ["spp", "noisy", "NFOR", "best OIDN-high (mode)", *models, f"{models[0]} / OIDN", f"{models[0]} / NFOR",
            "noise floor"]
    lines = ["| " + " | ".join(head) + " |", "|" + "---:|" * len(head)]
    for spp in rows.spps:
        oidn, mode = rows.best_oidn(scene, spp)
        ours = [rows.get(m, scene, spp) for m in models]
        nfor = rows.get("nfor", scene, spp)
        lines.append("| " + " | ".join([str(spp), _fmt(rows.get("noisy", scene, spp)), _fmt(nfor),
                                        f"{_fmt(oidn)} ({mode.removeprefix('oidn-high-')})", *map(_fmt, ours),
                                        _ratio(ours[0], oidn), _ratio(ours[0], nfor),
                                        _fmt(rows.floor(scene, spp))]) + " |")
    return lines


def _targets(rows: _Rows, scenes: list[str], held: list[str]) -> list[str]:
    """The issue's targets, each met or missed by how much (ratios: ours / bar)."""
    def worst(method: str, bar, spps, names) -> tuple[float, str]:
        ratios = [(ours / ref, f"{s} at {p} spp") for s in names for p in spps
                  if (ours := rows.get(method, s, p)) is not None and (ref := bar(s, p)) is not None]
        return max(ratios) if ratios else (float("nan"), "-")

    def oidn(s: str, p: int) -> float | None:
        return rows.best_oidn(s, p)[0]

    def noisy(s: str, p: int) -> float | None:
        return rows.get("noisy", s, p)

    def nfor(s: str, p: int) -> float | None:
        return rows.get("nfor", s, p)

    spps = [p for p in TARGET_SPPS if p in rows.spps]
    checks = [("library scenes, 4-64 spp: library-full <= best OIDN-high", worst(FULL, oidn, spps, scenes), 1.0),
              ("library scenes, 4-64 spp: library-full <= 0.8 x NFOR", worst(FULL, nfor, spps, scenes), 0.8),
              ("held-out scene: library-full <= 1.2 x best OIDN-high", worst(FULL, oidn, spps, held), 1.2),
              ("held-out scene, every spp: library-full better than the noisy input",
               worst(FULL, noisy, rows.spps, held), 1.0),
              ("library scenes: albedo_normal <= 1.1 x library-full",
               worst(ALBEDO_NORMAL, lambda s, p: rows.get(FULL, s, p), spps, scenes), 1.1)]
    lines = ["| target | worst ratio (where) | bar | met |", "|---|---:|---:|---|"]
    for name, (ratio, where), bar in checks:
        met = "yes" if ratio <= bar else ("no" if np.isfinite(ratio) else "not measured")
        lines.append(f"| {name} | {ratio:.2f} ({where}) | {bar} | {met} |")
    return lines


def _study_table(study: list[dict], rows: _Rows | None, spps: tuple[int, ...]) -> list[str]:
    """LOSO: one row per left-out scene and spp, beside the library model and the bars."""
    lines = ["| scene left out | spp | trained on the other scenes | library-full (all scenes) | best OIDN-high | "
             "NFOR | LOSO / OIDN |", "|---|---:|---:|---:|---:|---:|---:|"]
    for r in study:
        (scene,) = r["test_scenes"]
        for spp in spps:
            ours = r["relmse"].get(scene, {}).get(str(spp))
            full = rows.get(FULL, scene, spp) if rows else None
            oidn = rows.best_oidn(scene, spp)[0] if rows else None
            nfor = rows.get("nfor", scene, spp) if rows else None
            lines.append(f"| {scene} | {spp} | {_fmt(ours)} | {_fmt(full)} | {_fmt(oidn)} | {_fmt(nfor)} | "
                         f"{_ratio(ours, oidn)} |")
    return lines


def _ablation_table(study: list[dict], spps: tuple[int, ...]) -> list[str]:
    """Per variant: mean over seeds of the mean over scenes, +- half the seeds' range, and the
    ratio to 'base'."""
    per: dict[str, dict[int, list[float]]] = defaultdict(lambda: defaultdict(list))
    for r in study:
        for spp in spps:
            values = [by[str(spp)] for by in r["relmse"].values() if str(spp) in by]
            if values:
                per[r["variant"]][spp].append(float(np.mean(values)))
    base = {spp: float(np.mean(v)) for spp, v in per.get("base", {}).items()}
    head = ["variant", *(f"{s} spp" for s in spps), *(f"/ base at {s}" for s in spps)]
    lines = ["| " + " | ".join(head) + " |", "|---|" + "---:|" * (2 * len(spps))]
    for variant, by in per.items():
        cells = [f"{np.mean(by[s]):.2e} ± {(max(by[s]) - min(by[s])) / 2:.1e}" if by.get(s) else "-" for s in spps]
        ratios = [_ratio(float(np.mean(by[s])), base.get(s)) if by.get(s) else "-" for s in spps]
        lines.append(f"| {variant} | " + " | ".join(cells + ratios) + " |")
    return lines


def write_results_page(out: str, report_json: str, studies: dict[str, str], quickstart: str | None = None,
                       inference: str | None = None, notes: str | None = None) -> str:
    """Write the page to ``out``; returns its path. ``notes``: markdown appended as it is."""
    report = EvaluationReport.model_validate_json(open(report_json).read())
    rows = _Rows(report)
    held = sorted({i.scene for i in report.items if i.held_out})
    scenes = sorted({i.scene for i in report.items if not i.held_out})
    models = [m for m in (FULL, ALBEDO_NORMAL) if m in report.models] or list(report.models)
    info = {m.name: m for m in report.methods}
    date = dt.datetime.now(dt.UTC).date().isoformat()
    lines = [
        "# Results: the library models", "",
        f"Written by `mcdp study results` on {date} from `{report_json}` (made by `mcdp evaluate "
        "configs/library.yaml`) and the studies of `mcdp study loso` / `mcdp study ablation`. relMSE, mean over a "
        "scene's test items (0.1% trimmed per image), against path-traced references whose own estimated relMSE "
        "is the noise floor. The models never saw these items: they trained on the train items and were selected "
        "on the validation items.", "",
        f"Host: {report.host or 'unknown'}; evaluation device {report.variant} renders, models on the CPU.", "",
        "## Models", "",
        "| model | feature set | params | GFLOP/Mpx | training steps (planned) | stopped by |",
        "|---|---|---:|---:|---:|---|"]
    for m in models:
        t = info[m].training
        lines.append(f"| {m} | {t.feature_set if t else '-'} | {info[m].params} | "
                     f"{(info[m].flops_per_mpx or 0) / 1e9:.0f} | {t.steps_done if t else '-'} "
                     f"({t.steps_planned if t else '-'}) | {t.stopped_by if t else '-'} |")
    lines += ["", "## Targets", "", *_targets(rows, scenes, held), ""]
    for scene in scenes + (["all"] if ("noisy", "all", rows.spps[0]) in rows.by else []):
        lines += [f"## {scene}" + (" (every library scene)" if scene == "all" else " (test items)"), "",
                  *_scene_table(rows, scene, models), ""]
    for scene in held:
        lines += [f"## {scene}: held out, never trained on", "", *_scene_table(rows, scene, models), ""]
    if inference:
        bench = json.loads(open(inference).read().strip().splitlines()[-1])
        lines += ["## Speed", "", "`benchmarks/inference.py` (512 x 512, side by side in one run): "
                  + ", ".join(f"{k} {v}" for k, v in bench.items()), ""]
    if quickstart:
        qs = EvaluationReport.model_validate_json(open(quickstart).read())
        qrows = _Rows(qs)
        (qscene,) = sorted({i.scene for i in qs.items if not i.held_out}) or ["-"]
        lines += ["## `make demo`: the library model fine-tuned on the quickstart scene", "",
                  *_scene_table(qrows, qscene, list(qs.models) or ["kpcn"]), ""]
    spps = tuple(p for p in (4, 16, 64) if p in rows.spps)
    if "loso" in studies:
        loso = json.loads(open(studies["loso"]).read())
        steps = sorted({r["steps"] for r in loso})
        lines += ["## Leave one scene out", "", f"Each model trained on four library scenes ({steps} steps, validated "
                  "on those scenes only) and scored on the fifth scene's test items.", "",
                  *_study_table(loso, rows, spps), ""]
    if "ablation" in studies:
        abl = json.loads(open(studies["ablation"]).read())
        steps = sorted({r["steps"] for r in abl})
        seeds = len({r["seed"] for r in abl})
        lines += ["## Ablation", "", f"The library model's choices, one at a time, {seeds} seeds each ({steps} steps; "
                  "relMSE: mean over seeds of the mean over the library scenes' test items, ± half the seeds' range).",
                  "", *_ablation_table(abl, spps), ""]
    if notes:
        lines += [notes.strip(), ""]
    atomic.write_text(out, "\n".join(lines) + "\n")
    return out
