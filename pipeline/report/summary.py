"""The headline of a report: per spp, relMSE of the key methods on the test items (noisy, NFOR,
the best-accuracy and the fastest stock OIDN modes, the models) with their paired calls against
the best OIDN mode, their timings, the best method, every failure, stability verdicts and the
chosen model sizes, as data and as markdown (for a Prefect artifact)."""
from __future__ import annotations

from collections import Counter
from dataclasses import dataclass

import numpy as np

from pipeline.score.compare import error
from schemas.report import ALL_SCENES, FAILURES, VERDICTS, EvaluationReport, ResultRow, StabilityRow

#: Non-OIDN, non-model methods in the headline, where the report has them.
HEADLINE_METHODS = ("noisy", "nfor")
#: Marker of a cell where a method is worse than the noisy input (a failure).
WORSE_MARK = "✗"


def summary_rows(rows: list[ResultRow]) -> list[ResultRow]:
    """The rows headlines and charts without a scene axis use: every test scene pooled
    (``ALL_SCENES``) where there is more than one test scene, else the one test scene's rows."""
    test = [r for r in rows if not r.held_out]
    pooled = [r for r in test if r.scene == ALL_SCENES]
    return pooled or test


def oidn_picks(rows: list[ResultRow], oidn: list[str]) -> dict[str, str]:
    """Method -> role of the stock OIDN modes the headline shows: the best-accuracy one (lowest
    geometric mean relMSE over the spps of ``rows``) and the fastest one (lowest median time)."""
    mine = [r for r in rows if r.method in oidn]
    if not mine:
        return {}
    logs: dict[str, list[float]] = {}
    for r in mine:
        logs.setdefault(r.method, []).append(float(np.log(max(r.relmse, 1e-30))))
    best = min(logs, key=lambda m: float(np.mean(logs[m])))
    fastest = min(mine, key=lambda r: r.seconds_per_mpx).method
    return {best: "best-accuracy OIDN"} if best == fastest else {best: "best-accuracy OIDN", fastest: "fastest OIDN"}


@dataclass(frozen=True)
class Headline:
    """``cells[(method, spp)]``: that summary row; ``best[spp]``: the row of the lowest
    (floor-corrected) relMSE at that spp; ``roles``: method -> why it is shown (OIDN picks);
    ``scene``: what the rows cover."""

    methods: list[str]
    spps: list[int]
    cells: dict[tuple[str, int], ResultRow]
    best: dict[int, ResultRow]
    roles: dict[str, str]
    scene: str


def headline(report: EvaluationReport) -> Headline:
    rows = summary_rows(report.results)
    info = {m.name: m for m in report.methods}
    present = [m for m in dict.fromkeys(r.method for r in rows) if m in info]
    roles = oidn_picks(rows, [m for m in present if info[m].family == "oidn"])
    methods = [m for m in present if {m, *info[m].same_as} & set(HEADLINE_METHODS) or m in roles
               or info[m].family == "model" or m in report.models]
    spps = sorted({r.spp for r in rows})
    cells = {(r.method, r.spp): r for r in rows if r.method in methods}
    best = {spp: min((r for r in rows if r.spp == spp), key=error) for spp in spps}
    return Headline(methods, spps, cells, best, roles, rows[0].scene if rows else "")


def format_cell(row: ResultRow) -> str:
    """relMSE, the paired call against the best stock OIDN mode (ratio of means, 95% interval)
    and the failure mark."""
    text = f"{row.relmse:.4g}"
    p = row.paired
    if p is not None and p.call != "reference":
        text += f" ({p.ratio:.2f}x [{p.ratio_ci95[0]:.2f}, {p.ratio_ci95[1]:.2f}] {p.call})"
    return text + (f" {WORSE_MARK} worse than noisy" if row.worse_than_noisy else "")


def format_time(row: ResultRow) -> str:
    """Median seconds per megapixel with the interquartile range; 'untimed' for the input."""
    if row.seconds_per_mpx == 0:
        return "untimed"
    iqr = f" (IQR {row.seconds_iqr[0]:.3g}-{row.seconds_iqr[1]:.3g})" if row.seconds_iqr else ""
    return f"{row.seconds_per_mpx:.3g}{iqr}"


def format_best(row: ResultRow | None) -> str:
    """'method (relMSE)', with 'at floor' where the reference cannot judge the cell."""
    if row is None:
        return "n/a"
    return f"{row.method} ({row.relmse:.4g})" + (", at floor" if row.at_floor else "")


def failure_lines(report: EvaluationReport) -> list[str]:
    """One line per failure: a method worse than the noisy input in a cell, a denoiser failing a
    stress case."""
    noisy = {(r.scene, r.held_out, r.spp): r.relmse for r in report.results
             if r.method in {m.name for m in report.methods if m.family == "input"}}
    lines = [f"{r.method} is worse than the noisy input on {r.scene}{' (held out)' if r.held_out else ''} at "
             f"{r.spp} spp: relMSE {r.relmse:.3g} against {noisy.get((r.scene, r.held_out, r.spp), float('nan')):.3g}"
             for r in report.results if r.worse_than_noisy]
    return lines + [f"{r.method} on the stress case {r.case}: {r.verdict}" + (f" ({r.detail})" if r.detail else "")
                    for r in denoiser_cells(report) if r.failed]


def verdict_counts(report: EvaluationReport) -> dict[str, Counter]:
    """Method -> verdict -> cells, methods in matrix order."""
    out: dict[str, Counter] = {}
    for r in report.stability:
        out.setdefault(r.method, Counter())[r.verdict] += 1
    return out


def denoiser_cells(report: EvaluationReport) -> list[StabilityRow]:
    """Stability rows of every method but the noisy input (the input is the yardstick)."""
    inputs = {m.name for m in report.methods if m.family == "input"}
    return [r for r in report.stability if r.method not in inputs]


def stability_line(report: EvaluationReport) -> str:
    if not report.stability:
        return "Stability suite: not run."
    cells = denoiser_cells(report)
    counts = Counter(r.verdict for r in cells)
    failing = [f"{r.method} on {r.case} ({r.verdict})" for r in cells if r.failed]
    by_verdict = ", ".join(f"{counts[v]} {v}" for v in VERDICTS if counts[v])
    line = (f"Stability suite: {sum(counts[v] for v in FAILURES)} of {len(cells)} denoiser x case cells failed "
            f"({by_verdict})")
    return line + (": " + ", ".join(failing) if failing else ".")


def headline_markdown(report: EvaluationReport) -> str:
    """Markdown: a table of relMSE per spp for the headline methods (noisy, NFOR, the
    best-accuracy and the fastest stock OIDN modes, the models) with their paired calls and the
    best method, a row of their timings, then the failures, stability and model selection."""
    h = headline(report)
    names = [f"{m} ({h.roles[m]})" if m in h.roles else m for m in h.methods]
    lines = ["| spp | " + " | ".join(names) + " | best |", "|---:|" + "---:|" * len(h.methods) + "---|"]
    for spp in h.spps:
        cells = [format_cell(h.cells[(m, spp)]) if (m, spp) in h.cells else "n/a" for m in h.methods]
        lines.append(f"| {spp} | " + " | ".join(cells) + f" | {format_best(h.best[spp])} |")
    times = [format_time(h.cells[(m, h.spps[0])]) if (m, h.spps[0]) in h.cells else "n/a" for m in h.methods]
    lines.append("| s/Mpx | " + " | ".join(times) + " | |")
    timing = report.timing
    timed = (f"median of {timing.repeats} runs after {timing.warmup} warm-up, seconds per megapixel at "
             f"{timing.width} x {timing.height}, {timing.threads or 'default'} threads for every method, host "
             f"{timing.host or 'unknown'}") if timing else f"host {report.host or 'unknown'}"
    lines += ["", f"relMSE on the test items ({h.scene}), mean over items; in brackets the ratio to the best stock "
              "OIDN mode of the cell with its paired bootstrap 95% interval and the call (win/loss only where the "
              f"interval of the difference excludes 0; 'at floor': the reference is too noisy to judge); "
              f"{WORSE_MARK}: worse than the noisy input. Time: {timed}.", "", stability_line(report)]
    lines += [f"\n**Failure:** {f}" for f in report.failures]
    lines += [f"\n**Note:** {n}" for n in report.notes]
    if report.model_choice:
        lines += ["", choice_line(report)]
    chosen = [f"{r.scene}: {r.model}" for r in report.model_selection if r.chosen]
    if chosen:
        lines += ["", "Learning-speed study (from scratch, equal steps), smallest size within tolerance on validation "
                  "items, per scene: " + ", ".join(chosen) + "."]
    return "\n".join(lines) + "\n"


def choice_line(report: EvaluationReport) -> str:
    """The choice among trained models in one sentence: per scene the model chosen, its
    validation relMSE and time against the most accurate model's."""
    parts = []
    for scene in dict.fromkeys(r.scene for r in report.model_choice):
        rows = [r for r in report.model_choice if r.scene == scene]
        pick, best = next(r for r in rows if r.chosen), min(rows, key=lambda r: r.val_relmse)
        time = pick.s_per_mpx / max(best.s_per_mpx, 1e-12)
        versus = "" if pick is best else (f" ({pick.val_relmse / best.val_relmse:.2f}x the error, {time:.2f}x the "
                                          f"time of {best.model})")
        parts.append(f"{scene}: {pick.model}{versus}")
    tol = report.choice_tolerance or 0.0
    return (f"Model per scene (the fastest trained model within {tol:.0%} of the best validation relMSE): "
            + "; ".join(parts) + ".")
