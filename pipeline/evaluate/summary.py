"""The headline of a report: per spp, relMSE and time of the key methods, stability failures and
the chosen model sizes, as data and as markdown (for a Prefect artifact)."""
from __future__ import annotations

from dataclasses import dataclass

from pipeline.evaluate.charts import scene_means
from schemas.report import EvaluationReport

#: Non-model methods in the headline, where the report has them (models are always shown).
HEADLINE_METHODS = ("noisy", "nfor", "oidn-high-clean")


@dataclass(frozen=True)
class Headline:
    """``cells[(method, spp)]`` = (relMSE, seconds per megapixel), means over scenes; ``best[spp]``
    = (method, relMSE) of the lowest relMSE among all methods at that spp."""

    methods: list[str]
    spps: list[int]
    cells: dict[tuple[str, int], tuple[float, float]]
    best: dict[int, tuple[str, float]]


def headline(report: EvaluationReport) -> Headline:
    present = list(dict.fromkeys(r.method for r in report.results))
    families = {m.name: m.family for m in report.methods}
    methods = [m for m in present if m in HEADLINE_METHODS or families.get(m) == "model" or m in report.models]
    spps = sorted({r.spp for r in report.results})
    cells, best = {}, {}
    for spp in spps:
        means = scene_means(report.results, spp)
        for m in methods:
            if m in means:
                cells[(m, spp)] = (means[m]["relmse"], means[m]["seconds_per_mpx"])
        name = min(means, key=lambda m: means[m]["relmse"])
        best[spp] = (name, means[name]["relmse"])
    return Headline(methods, spps, cells, best)


def format_cell(relmse: float, seconds: float) -> str:
    return f"{relmse:.4g}" if seconds == 0 else f"{relmse:.4g} ({seconds:.3g} s/Mpx)"


def stability_line(report: EvaluationReport) -> str:
    if not report.stability:
        return "Stability suite: not run."
    crashed = sum(r.crashed for r in report.stability)
    nonfinite = sum(r.nonfinite > 0 and not r.crashed for r in report.stability)
    failing = sorted({f"{r.method} on {r.case}" for r in report.stability if r.failed})
    line = (f"Stability suite: {crashed + nonfinite} of {len(report.stability)} method x case cells failed "
            f"({crashed} crashed, {nonfinite} non-finite output)")
    return line + (": " + ", ".join(failing) if failing else ".")


def headline_markdown(report: EvaluationReport) -> str:
    """Markdown: a table of relMSE (and time) per spp for the headline methods and the best
    method, then one line on stability and one on model selection."""
    h = headline(report)
    lines = ["| spp | " + " | ".join(h.methods) + " | best |", "|---:|" + "---:|" * len(h.methods) + "---|"]
    for spp in h.spps:
        cells = [format_cell(*h.cells[(m, spp)]) if (m, spp) in h.cells else "n/a" for m in h.methods]
        name, err = h.best[spp]
        lines.append(f"| {spp} | " + " | ".join(cells) + f" | {name} ({err:.4g}) |")
    lines += ["", "relMSE, mean over scenes and items (time: median warm seconds per megapixel, "
              f"host {report.host or 'unknown'}).", "", stability_line(report)]
    chosen = [f"{r.scene}: {r.model}" for r in report.model_selection if r.chosen]
    if chosen:
        lines += ["", "Model size chosen per scene: " + ", ".join(chosen) + "."]
    return "\n".join(lines) + "\n"
