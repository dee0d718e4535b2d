"""Report charts as figures and PNG data URIs (matplotlib, Agg canvas: no display, no global
pyplot state).

Every figure uses matplotlib's constrained layout with the legend outside the axes, so axis
labels, tick labels and the legend lie inside the saved image. Each method family has its own
marker shape; trained models are drawn larger, with thicker lines, on top. Untimed methods (0
s/Mpx, the noisy input) cannot sit on a log time axis: they are dashed horizontal lines. The
reference noise floor (``ResultRow.noise_floor``) is a grey dotted line on relMSE axes.
"""
from __future__ import annotations

import base64
import io
from dataclasses import dataclass

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure
from matplotlib.ticker import NullLocator

from pipeline.report.summary import summary_rows
from schemas.report import ALL_SCENES, MethodInfo, Night, ResultRow

#: (ResultRow field, axis label, higher is better) of the accuracy-against-speed panels.
SPEED_PANELS = (("relmse", "relMSE", False), ("ssim", "SSIM", True), ("flip", "FLIP (HDR)", False))
#: Marker per method family (unknown families: a diamond).
FAMILY_MARKERS = {"input": "X", "baseline": "s", "oidn": "^", "model": "*"}
#: Colours of trained models (saturated, first) and of every other method.
MODEL_COLORS = ("#d62728", "#1f77b4", "#2ca02c", "#9467bd", "#ff7f0e")
OTHER_COLORS = ("#7f7f7f", "#8c564b", "#bcbd22", "#17becf", "#e377c2", "#aec7e8", "#98df8a", "#c49c94",
                "#dbdb8d", "#9edae5", "#c5b0d5", "#f7b6d2", "#ffbb78", "#393b79", "#637939", "#843c39")
FLOOR_STYLE = {"color": "0.4", "ls": ":", "lw": 1.5}


@dataclass(frozen=True)
class Style:
    """How one method is drawn."""

    color: str
    marker: str
    size: float
    linewidth: float
    zorder: int
    label: str


def method_styles(methods: list[MethodInfo]) -> dict[str, Style]:
    """A stable style per method, in order: family marker, models highlighted, labelled with every
    identical mode (``MethodInfo.label``)."""
    out, models, others = {}, 0, 0
    for m in methods:
        if m.family == "model":
            out[m.name] = Style(MODEL_COLORS[models % len(MODEL_COLORS)], "*", 14.0, 2.5, 5, m.label)
            models += 1
        else:
            out[m.name] = Style(OTHER_COLORS[others % len(OTHER_COLORS)], FAMILY_MARKERS.get(m.family, "D"), 6.0,
                                1.2, 3, m.label)
            others += 1
    return out


def figure_uri(fig: Figure, dpi: int = 100) -> str:
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=dpi)
    return "data:image/png;base64," + base64.b64encode(buf.getvalue()).decode("ascii")


def _figure(width: float, height: float) -> Figure:
    fig = Figure(figsize=(width, height), layout="constrained")
    FigureCanvasAgg(fig)
    return fig


def _legend(fig: Figure, axes) -> None:
    """One legend for the figure, outside the axes on the right, from every panel's entries."""
    entries: dict[str, object] = {}
    for ax in np.ravel(axes):
        for handle, label in zip(*ax.get_legend_handles_labels()):
            entries.setdefault(label, handle)
    fig.legend(list(entries.values()), list(entries), loc="outside right upper", fontsize="small", frameon=False)


def pareto_front(xs: list[float], ys: list[float], higher_is_better: bool = False) -> list[int]:
    """Indices of the points no other point beats in both cost ``x`` (lower is better) and
    quality ``y``, sorted by x. Ties in x keep only the best y."""
    sign = -1.0 if higher_is_better else 1.0
    front, best = [], np.inf
    for i in sorted(range(len(xs)), key=lambda i: (xs[i], sign * ys[i])):
        if sign * ys[i] < best:
            front.append(i)
            best = sign * ys[i]
    return front


def speed_accuracy_figure(rows: list[ResultRow], spp: int, styles: dict[str, Style]) -> Figure:
    """One panel per metric on the test summary rows at ``spp``: x = seconds per megapixel (log),
    y = the metric, one point per method, the Pareto front as a line, the noise floor on relMSE."""
    at = [r for r in summary_rows(rows) if r.spp == spp]
    fig = _figure(4.0 * len(SPEED_PANELS) + 2.5, 3.8)
    axes = fig.subplots(1, len(SPEED_PANELS))
    timed = [r for r in at if r.seconds_per_mpx > 0]
    for ax, (field, label, higher) in zip(axes, SPEED_PANELS):
        for r in at:
            s = styles[r.method]
            if r.seconds_per_mpx <= 0:
                ax.axhline(getattr(r, field), color=s.color, ls="--", lw=s.linewidth, label=f"{s.label} (untimed)")
            else:
                ax.plot([r.seconds_per_mpx], [getattr(r, field)], ls="none", marker=s.marker, ms=s.size,
                        color=s.color, zorder=s.zorder, label=s.label)
        xs, ys = [r.seconds_per_mpx for r in timed], [getattr(r, field) for r in timed]
        front = pareto_front(xs, ys, higher)
        if front:
            ax.plot([xs[i] for i in front], [ys[i] for i in front], color="k", lw=1, alpha=0.6, label="Pareto front")
        if field == "relmse":
            ax.set_yscale("log")
            if at:
                ax.axhline(at[0].noise_floor, **FLOOR_STYLE, label="reference noise floor")
        ax.set(xscale="log", xlabel="seconds per megapixel", ylabel=label, title=f"{label} at {spp} spp")
        ax.grid(True, which="both", alpha=0.3)
    _legend(fig, axes)
    return fig


def _scene_title(row: ResultRow) -> str:
    if row.held_out:
        return f"{row.scene} (held out)"
    return "all test scenes" if row.scene == ALL_SCENES else row.scene


def error_spp_figure(rows: list[ResultRow], styles: dict[str, Style]) -> Figure:
    """relMSE against spp, log-log, one panel per scene (test scenes, all of them pooled, then
    held-out scenes), one line per method, the reference noise floor dotted."""
    panels = list(dict.fromkeys((r.scene, r.held_out) for r in rows))
    cols = min(len(panels), 3)
    nrows = -(-len(panels) // cols)
    fig = _figure(4.6 * cols + 2.5, 3.6 * nrows)
    axes = fig.subplots(nrows, cols, squeeze=False).ravel()
    for ax, (scene, held_out) in zip(axes, panels):
        mine = [r for r in rows if (r.scene, r.held_out) == (scene, held_out)]
        for method in dict.fromkeys(r.method for r in mine):
            s = styles[method]
            pts = sorted((r.spp, r.relmse) for r in mine if r.method == method)
            ax.plot(*zip(*pts), marker=s.marker, ms=s.size * 0.7, lw=s.linewidth, color=s.color, zorder=s.zorder,
                    label=s.label)
        floor = sorted({(r.spp, r.noise_floor) for r in mine})
        ax.plot(*zip(*floor), **FLOOR_STYLE, label="reference noise floor")
        spps = sorted({r.spp for r in mine})
        ax.set(xscale="log", yscale="log", xlabel="spp", ylabel="relMSE", title=_scene_title(mine[0]))
        ax.set_xticks(spps, [str(s) for s in spps])
        ax.xaxis.set_minor_locator(NullLocator())
        ax.grid(True, which="both", alpha=0.3)
    for ax in axes[len(panels):]:
        ax.set_visible(False)
    _legend(fig, axes[: len(panels)])
    return fig


def trend_figure(nights: list[Night]) -> Figure:
    """relMSE per night, one panel per spp, one line per method (dates in order)."""
    dates = [n.date for n in nights]
    spps = sorted({s.spp for n in nights for s in n.summary})
    methods = list(dict.fromkeys(s.method for n in nights for s in n.summary))
    colors = {m: OTHER_COLORS[i % len(OTHER_COLORS)] for i, m in enumerate(methods)}
    cols = min(len(spps), 3) or 1
    nrows = max(1, -(-len(spps) // cols))
    fig = _figure(4.6 * cols + 2.5, 3.6 * nrows)
    axes = fig.subplots(nrows, cols, squeeze=False).ravel()
    for ax, spp in zip(axes, spps):
        for m in methods:
            pts = [(i, s.relmse) for i, n in enumerate(nights) for s in n.summary if s.method == m and s.spp == spp]
            if pts:
                ax.plot(*zip(*pts), marker="o", ms=3, color=colors[m], label=m)
        ax.set(yscale="log", ylabel="relMSE", title=f"{spp} spp")
        ax.set_xticks(range(len(dates)), dates, rotation=45, ha="right", fontsize="small")
        ax.grid(True, which="both", alpha=0.3)
    for ax in axes[len(spps):]:
        ax.set_visible(False)
    _legend(fig, axes[: max(len(spps), 1)])
    return fig
