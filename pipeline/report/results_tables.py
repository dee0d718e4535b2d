"""The tables of docs/results.md from one evaluation report: per scene and spp the key methods
with the paired ratio to the best stock OIDN mode, the targets (met, missed or undecided per
cell, at-floor cells and failed bars left out) and the fair timings."""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from pipeline.report.summary import format_time, oidn_picks, summary_rows
from pipeline.score.compare import error
from schemas.report import EvaluationReport, ResultRow

FULL, ALBEDO_NORMAL = "library-full", "library-albedo-normal"
TARGET_SPPS = (4, 8, 16, 32, 64)
#: Mark of a value worse than the noisy input in its cell.
FAILED = "FAILED"


class Rows:
    """A report's rows by (method, scene, spp), with each cell's best stock OIDN mode."""

    def __init__(self, report: EvaluationReport):
        self.report = report
        self.by: dict[tuple[str, str, int], ResultRow] = {(r.method, r.scene, r.spp): r for r in report.results}
        self.oidn = [m.name for m in report.methods if m.family == "oidn"]
        self.spps = sorted({r.spp for r in report.results})

    def get(self, method: str, scene: str, spp: int) -> ResultRow | None:
        return self.by.get((method, scene, spp))

    def cell(self, scene: str, spp: int) -> list[ResultRow]:
        return [r for (_, s, p), r in self.by.items() if s == scene and p == spp]

    def best_oidn(self, scene: str, spp: int) -> ResultRow | None:
        """The cell's paired reference (the lowest-relMSE stock OIDN mode)."""
        stock = [r for r in self.cell(scene, spp) if r.method in self.oidn]
        return min(stock, key=lambda r: r.relmse) if stock else None


def _fmt(row: ResultRow | None) -> str:
    if row is None:
        return "-"
    return f"{row.relmse:.2e}" + (f" {FAILED}" if row.worse_than_noisy else "")


def _ratio(a: float | None, b: float | None) -> str:
    return "-" if a is None or b is None or b <= 0 or a < 0 else f"{a / b:.2f}"


def _paired(row: ResultRow | None) -> str:
    p = row.paired if row is not None else None
    if p is None or p.call == "reference":
        return "-"
    return f"{p.ratio:.2f} [{p.ratio_ci95[0]:.2f}, {p.ratio_ci95[1]:.2f}] {p.call}"


def _floor(rows: Rows, scene: str, spp: int) -> str:
    cell = rows.cell(scene, spp)
    if not cell:
        return "-"
    best = min(error(r) for r in cell)
    share = f" ({cell[0].noise_floor / best:.0%} of best)" if best > 0 else ""
    return f"{cell[0].noise_floor:.2e}{share}" + (" at floor" if cell[0].at_floor else "")


def scene_table(rows: Rows, scene: str, models: list[str], held_out: bool = False) -> list[str]:
    """Markdown lines: per spp noisy, NFOR, the best OIDN mode, the models, the first model's
    paired ratio to OIDN (95% interval, call), its floor-corrected ratio, its ratio to NFOR and
    the noise floor."""
    ours = models[0]
    head = ["spp", "noisy", "NFOR", "best OIDN (mode)", *models, f"{ours} / OIDN [95%] call",
            f"{ours} / OIDN floor-corrected", f"{ours} / NFOR", "noise floor"]
    lines = ["| " + " | ".join(head) + " |", "|" + "---:|" * len(head)]
    for spp in rows.spps:
        oidn, mine, nfor = rows.best_oidn(scene, spp), rows.get(ours, scene, spp), rows.get("nfor", scene, spp)
        mode = oidn.method.removeprefix("oidn-") if oidn else "-"
        corrected = _ratio(mine.relmse_corrected, oidn.relmse_corrected) if mine and oidn else "-"
        to_nfor = _ratio(mine.relmse, nfor.relmse) if mine and nfor else "-"
        if nfor is not None and nfor.worse_than_noisy:
            to_nfor += " (NFOR failed)"
        lines.append("| " + " | ".join([str(spp), _fmt(rows.get("noisy", scene, spp)), _fmt(nfor),
                                        f"{_fmt(oidn)} ({mode})", *(_fmt(rows.get(m, scene, spp)) for m in models),
                                        _paired(mine), corrected, to_nfor, _floor(rows, scene, spp)]) + " |")
    return lines


@dataclass(frozen=True)
class Target:
    """``method`` <= ``factor`` x ``bar`` (a method name, or None: the cell's best OIDN mode, then
    judged on the paired interval) on ``scenes`` at ``spps``."""

    name: str
    method: str
    bar: str | None
    factor: float
    scenes: list[str]
    spps: list[int]


def _status(rows: Rows, t: Target, scene: str, spp: int) -> tuple[str, float] | None:
    """(met | missed | undecided | at floor | bar failed, ratio) of one cell; None where absent."""
    ours = rows.get(t.method, scene, spp)
    bar = rows.best_oidn(scene, spp) if t.bar is None else rows.get(t.bar, scene, spp)
    if ours is None or bar is None or bar.relmse <= 0:
        return None
    ratio = ours.relmse / bar.relmse
    if ours.at_floor:
        return "at floor", ratio
    if bar.worse_than_noisy:
        return "bar failed", ratio
    p = ours.paired
    if t.bar is None and p is not None and p.reference == bar.method:
        low, high = p.ratio_ci95
        return ("met" if high <= t.factor else "missed" if low > t.factor else "undecided"), p.ratio
    return ("met" if ratio <= t.factor else "missed"), ratio


STATUSES = ("met", "missed", "undecided", "at floor", "bar failed")


def _target_line(rows: Rows, t: Target) -> str:
    cells = [(s, p, _status(rows, t, s, p)) for s in t.scenes for p in t.spps]
    cells = [(s, p, st) for s, p, st in cells if st is not None]
    counts = {k: sum(st[0] == k for _, _, st in cells) for k in STATUSES}
    judged = [(st[1], f"{s} at {p} spp") for s, p, st in cells if st[0] in ("met", "missed", "undecided")]
    ratio, where = max(judged) if judged else (float("nan"), "-")
    met = ("no" if counts["missed"] else "undecided" if counts["undecided"] else "yes") if judged else "not measured"
    worst = f"{ratio:.2f} ({where})" if np.isfinite(ratio) else "-"
    return f"| {t.name} | {worst} | {t.factor:g} | " + " / ".join(str(counts[k]) for k in STATUSES) + f" | {met} |"


def targets_table(rows: Rows, scenes: list[str], held: list[str]) -> list[str]:
    """The library targets, each per cell met, missed or undecided (the paired interval spans the
    bar), with at-floor cells and cells whose bar failed (worse than noisy) counted apart."""
    spps = [p for p in TARGET_SPPS if p in rows.spps]
    targets = [Target("library scenes, 4-64 spp: library-full <= best OIDN", FULL, None, 1.0, scenes, spps),
               Target("library scenes, 4-64 spp: library-full <= 0.8 x NFOR", FULL, "nfor", 0.8, scenes, spps),
               Target("held-out scene: library-full <= 1.2 x best OIDN", FULL, None, 1.2, held, spps),
               Target("held-out scene, every spp: library-full better than the noisy input", FULL, "noisy", 1.0,
                      held, rows.spps),
               Target("library scenes: albedo_normal <= 1.1 x library-full", ALBEDO_NORMAL, FULL, 1.1, scenes, spps)]
    return ["| target | worst ratio (where) | bar | cells: " + " / ".join(STATUSES) + " | met |",
            "|---|---:|---:|---:|---|", *(_target_line(rows, t) for t in targets)]


def speed_lines(report: EvaluationReport, model: str) -> list[str]:
    """The model beside the best-accuracy and the fastest stock OIDN modes, timed the same way."""
    t = report.timing
    rows = summary_rows(report.results)
    first = {r.method: r for r in rows if r.spp == rows[0].spp} if rows else {}
    picks = oidn_picks(rows, [m.name for m in report.methods if m.family == "oidn"])
    if t is None or model not in first:
        return ["not timed"]
    ours = first[model].seconds_per_mpx
    lines = [f"Every method timed the same way: {t.width} x {t.height} ({t.source}), {t.warmup} warm-up run, then "
             f"the median of {t.repeats} runs, {t.threads or 'default'} CPU threads each.", "",
             f"| method | role | s/Mpx (IQR) | {model} / this |", "|---|---|---:|---:|",
             f"| {model} | model | {format_time(first[model])} | 1.00 |"]
    for name, role in picks.items():
        lines.append(f"| {name} | {role} | {format_time(first[name])} | {_ratio(ours, first[name].seconds_per_mpx)} |")
    return lines


def fine_tunes(report: EvaluationReport) -> dict[str, str]:
    """Each fine-tuned OIDN network among the report's models -> the stock OIDN mode that runs
    the network it started from (``MethodInfo.stock``), as the report names it (identical modes
    merged under their first name)."""
    named = {alias: m.name for m in report.methods for alias in (m.name, *m.same_as)}
    return {m.name: named[m.stock] for m in report.methods if m.stock in named}


def fine_tune_table(rows: Rows, scenes: list[str], pairs: dict[str, str]) -> list[str]:
    """Markdown lines: per fine-tuned network and spp, its relMSE over its stock network's (the
    same network, inputs and speed) on each scene, floor-corrected in brackets; below 1.00 the
    fine-tune is better."""
    head = ["model / stock", "spp", *scenes]
    lines = ["| " + " | ".join(head) + " |", "|---|" + "---:|" * (len(head) - 1)]
    for model, stock in pairs.items():
        for spp in rows.spps:
            cells = []
            for scene in scenes:
                mine, base = rows.get(model, scene, spp), rows.get(stock, scene, spp)
                cells.append("-" if mine is None or base is None else
                             f"{_ratio(mine.relmse, base.relmse)} "
                             f"({_ratio(mine.relmse_corrected, base.relmse_corrected)})")
            lines.append(f"| {model} / {stock} | {spp} | " + " | ".join(cells) + " |")
    return lines
