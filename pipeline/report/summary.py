"""The headline of a report: per spp, relMSE and time of the key methods on the test items, the
methods tied for best within the reference noise, stability verdicts and the chosen model sizes,
as data and as markdown (for a Prefect artifact)."""
from __future__ import annotations

from collections import Counter
from dataclasses import dataclass

from schemas.report import ALL_SCENES, FAILURES, VERDICTS, EvaluationReport, ResultRow, StabilityRow

#: Non-model methods in the headline, where the report has them (models are always shown).
HEADLINE_METHODS = ("noisy", "nfor", "oidn-high-clean")


def summary_rows(rows: list[ResultRow]) -> list[ResultRow]:
    """The rows headlines and charts without a scene axis use: every test scene pooled
    (``ALL_SCENES``) where there is more than one test scene, else the one test scene's rows."""
    test = [r for r in rows if not r.held_out]
    pooled = [r for r in test if r.scene == ALL_SCENES]
    return pooled or test


@dataclass(frozen=True)
class Headline:
    """``cells[(method, spp)]``: that summary row; ``best[spp]``: the rows within the reference
    noise floor of the lowest relMSE at that spp, best first; ``scene``: what the rows cover."""

    methods: list[str]
    spps: list[int]
    cells: dict[tuple[str, int], ResultRow]
    best: dict[int, list[ResultRow]]
    scene: str


def headline(report: EvaluationReport) -> Headline:
    rows = summary_rows(report.results)
    present = list(dict.fromkeys(r.method for r in rows))
    info = {m.name: m for m in report.methods}
    wanted = set(HEADLINE_METHODS) | set(report.models)
    methods = [m for m in present if m in info and ({m, *info[m].same_as} & wanted or info[m].family == "model")]
    spps = sorted({r.spp for r in rows})
    cells = {(r.method, r.spp): r for r in rows if r.method in methods}
    best = {spp: sorted((r for r in rows if r.spp == spp and r.within_noise), key=lambda r: r.relmse) for spp in spps}
    return Headline(methods, spps, cells, best, rows[0].scene if rows else "")


def format_cell(row: ResultRow) -> str:
    text = f"{row.relmse:.4g}"
    return text if row.seconds_per_mpx == 0 else f"{text} ({row.seconds_per_mpx:.3g} s/Mpx)"


def format_best(rows: list[ResultRow]) -> str:
    """'a (relMSE)', or 'a (relMSE) ~ b ~ c' when b and c are within the reference noise of it."""
    if not rows:
        return "n/a"
    ties = "".join(f" ~ {r.method}" for r in rows[1:])
    return f"{rows[0].method} ({rows[0].relmse:.4g}){ties}"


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
    """Markdown: a table of relMSE (and time) per spp for the headline methods and the best
    methods, then one line on stability and one on model selection."""
    h = headline(report)
    lines = ["| spp | " + " | ".join(h.methods) + " | best |", "|---:|" + "---:|" * len(h.methods) + "---|"]
    for spp in h.spps:
        cells = [format_cell(h.cells[(m, spp)]) if (m, spp) in h.cells else "n/a" for m in h.methods]
        lines.append(f"| {spp} | " + " | ".join(cells) + f" | {format_best(h.best[spp])} |")
    timing = report.timing
    timed = (f"median seconds per megapixel at {timing.width} x {timing.height}, {timing.threads or 'default'} "
             f"threads, host {timing.host or 'unknown'}") if timing else f"host {report.host or 'unknown'}"
    lines += ["", f"relMSE on the test items ({h.scene}), mean over items; '~': within the reference noise floor "
              f"of the best (not significant). Time: {timed}.", "", stability_line(report)]
    lines += [f"\n**Note:** {n}" for n in report.notes]
    chosen = [f"{r.scene}: {r.model}" for r in report.model_selection if r.chosen]
    if chosen:
        lines += ["", "Model size chosen on validation items, per scene: " + ", ".join(chosen) + "."]
    return "\n".join(lines) + "\n"
