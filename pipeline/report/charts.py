"""Report charts as figures and PNG data URIs (matplotlib, Agg canvas: no display, no global
pyplot state).

Every figure uses matplotlib's constrained layout with the legend outside the axes, so axis
labels, tick labels and the legend lie inside the saved image. Colours are the Okabe-Ito palette
(colour-blind safe), cycled; each method family has its own marker shape, OIDN's input sets
three more (colour only, + auxiliaries, + prefiltered auxiliaries) and its qualities the fill
and line style (fast hollow and dotted, balanced dashed, high solid), so modes stay apart
without colour; trained models are stars, larger, on top. Untimed methods (0 s/Mpx, the noisy
input) cannot sit on a log time axis: they are dashed horizontal lines. The reference noise
floor (``ResultRow.noise_floor``) is a grey dotted line on relMSE axes; relMSE points carry
their 90% interval over items; a method worse than the noisy input in a cell is circled in
black ("worse than noisy"). ``paired_figure`` zooms in on the cluster of best methods: each
method's relMSE over the cell's best stock OIDN mode, with its paired 95% interval.
"""
from __future__ import annotations

import base64
import io
import re
from dataclasses import dataclass

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure
from matplotlib.ticker import NullLocator

from pipeline.report.summary import summary_rows
from schemas.report import ALL_SCENES, MethodInfo, Night, ResultRow

#: (ResultRow field, axis label, higher is better) of the accuracy-against-speed panels.
SPEED_PANELS = (("relmse", "relMSE", False), ("ssim", "SSIM", True), ("flip", "FLIP (HDR)", False))
#: Marker per method family (unknown families: a diamond), and per OIDN input set.
FAMILY_MARKERS = {"input": "X", "baseline": "s", "oidn": "^", "model": "*"}
OIDN_MARKERS = {"color": "^", "aux": "v", "clean": "D"}
#: OIDN quality -> (marker filled, line style).
OIDN_QUALITY_STYLE = {"fast": (False, ":"), "balanced": (True, "--"), "high": (True, "-")}
OIDN_NAME = re.compile(r"^oidn-(fast|balanced|high)-(color|aux|clean)$")
#: Okabe & Ito's colour-blind safe palette (black last: also the failure ring); models take the
#: first colours, every other method the next ones.
OKABE_ITO = ("#D55E00", "#0072B2", "#009E73", "#E69F00", "#56B4E9", "#CC79A7", "#F0E442", "#000000")
FLOOR_STYLE = {"color": "0.4", "ls": ":", "lw": 1.5}
WORSE_STYLE = {"marker": "o", "ms": 16, "mfc": "none", "mec": "k", "mew": 1.5, "ls": "none", "zorder": 6}
WORSE_LABEL = "worse than noisy (failure)"
#: The zoomed panel shows ratios to the best OIDN mode up to this factor (others: arrows at the top).
ZOOM_MAX = 3.0


@dataclass(frozen=True)
class Style:
    """How one method is drawn."""

    color: str
    marker: str
    size: float
    linewidth: float
    zorder: int
    label: str
    filled: bool = True
    linestyle: str = "-"

    def marker_kw(self, scale: float = 1.0) -> dict:
        return {"marker": self.marker, "ms": self.size * scale, "color": self.color,
                "mfc": self.color if self.filled else "none", "zorder": self.zorder}


def method_styles(methods: list[MethodInfo]) -> dict[str, Style]:
    """A stable style per method, in order (module doc), labelled with every identical mode
    (``MethodInfo.label``)."""
    models = [m for m in methods if m.family == "model"]
    out = {m.name: Style(OKABE_ITO[i % len(OKABE_ITO)], "*", 14.0, 2.5, 5, m.label) for i, m in enumerate(models)}
    for i, m in enumerate(m for m in methods if m.family != "model"):
        color = "0.45" if m.family == "input" else OKABE_ITO[(len(models) + i) % (len(OKABE_ITO) - 1)]
        oidn = OIDN_NAME.match(m.name)
        if oidn:
            filled, ls = OIDN_QUALITY_STYLE[oidn.group(1)]
            out[m.name] = Style(color, OIDN_MARKERS[oidn.group(2)], 7.0, 1.2, 3, m.label, filled, ls)
        else:
            out[m.name] = Style(color, FAMILY_MARKERS.get(m.family, "D"), 6.0, 1.2, 3, m.label)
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
                ax.plot([r.seconds_per_mpx], [getattr(r, field)], ls="none", **s.marker_kw(), label=s.label)
                if r.worse_than_noisy:
                    ax.plot([r.seconds_per_mpx], [getattr(r, field)], **WORSE_STYLE, label=WORSE_LABEL)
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


def _grid(panels: int) -> tuple[Figure, np.ndarray]:
    cols = min(panels, 3)
    nrows = -(-panels // cols)
    fig = _figure(4.6 * cols + 2.5, 3.6 * nrows)
    return fig, fig.subplots(nrows, cols, squeeze=False).ravel()


def _spp_axis(ax, spps: list[int]) -> None:
    ax.set_xscale("log")
    ax.set_xticks(spps, [str(s) for s in spps])
    ax.xaxis.set_minor_locator(NullLocator())
    ax.grid(True, which="both", alpha=0.3)


def _error_panel(ax, mine: list[ResultRow], styles: dict[str, Style]) -> None:
    for method in dict.fromkeys(r.method for r in mine):
        s = styles[method]
        pts = sorted((r for r in mine if r.method == method), key=lambda r: r.spp)
        x, y = [r.spp for r in pts], [r.relmse for r in pts]
        lo = [r.relmse - (r.relmse_ci90 or (r.relmse, r.relmse))[0] for r in pts]
        hi = [(r.relmse_ci90 or (r.relmse, r.relmse))[1] - r.relmse for r in pts]
        ax.errorbar(x, y, yerr=[lo, hi], lw=s.linewidth, ls=s.linestyle, capsize=2, label=s.label,
                    **s.marker_kw(0.7))
        worse = [(r.spp, r.relmse) for r in pts if r.worse_than_noisy]
        if worse:
            ax.plot(*zip(*worse), **WORSE_STYLE, label=WORSE_LABEL)
    floor = sorted({(r.spp, r.noise_floor) for r in mine})
    ax.plot(*zip(*floor), **FLOOR_STYLE, label="reference noise floor")
    ax.set(yscale="log", xlabel="spp", ylabel="relMSE", title=_scene_title(mine[0]))
    _spp_axis(ax, sorted({r.spp for r in mine}))


def error_spp_figure(rows: list[ResultRow], styles: dict[str, Style]) -> Figure:
    """relMSE against spp, log-log, one panel per scene (test scenes, all of them pooled, then
    held-out scenes), one line per method with its 90% interval over items, failures circled,
    the reference noise floor dotted."""
    panels = list(dict.fromkeys((r.scene, r.held_out) for r in rows))
    fig, axes = _grid(len(panels))
    for ax, key in zip(axes, panels):
        _error_panel(ax, [r for r in rows if (r.scene, r.held_out) == key], styles)
    for ax in axes[len(panels):]:
        ax.set_visible(False)
    _legend(fig, axes[: len(panels)])
    return fig


def _paired_panel(ax, mine: list[ResultRow], styles: dict[str, Style]) -> None:
    spps = sorted({r.spp for r in mine})
    near = {r.method for r in mine if r.paired is not None and r.paired.ratio <= ZOOM_MAX}
    for method in dict.fromkeys(r.method for r in mine if r.method in near):
        s = styles[method]
        pts = sorted((r for r in mine if r.method == method and r.paired is not None), key=lambda r: r.spp)
        ratio = [min(r.paired.ratio, ZOOM_MAX) for r in pts]
        lo = [max(r - min(p.paired.ratio_ci95[0], ZOOM_MAX), 0.0) for r, p in zip(ratio, pts)]
        hi = [max(min(p.paired.ratio_ci95[1], ZOOM_MAX) - r, 0.0) for r, p in zip(ratio, pts)]
        ax.errorbar([r.spp for r in pts], ratio, yerr=[lo, hi], lw=s.linewidth, ls=s.linestyle, capsize=2,
                    label=s.label, **s.marker_kw(0.7))
        worse = [(r.spp, min(r.paired.ratio, ZOOM_MAX)) for r in pts if r.worse_than_noisy]
        if worse:
            ax.plot(*zip(*worse), **WORSE_STYLE, label=WORSE_LABEL)
    floored = [r.spp for r in mine if r.at_floor]
    for spp in sorted(set(floored)):
        ax.axvspan(spp / 1.15, spp * 1.15, color="0.85", zorder=0, label="at floor: no call")
    ax.axhline(1.0, color="k", lw=1)
    ax.set(ylim=(None, ZOOM_MAX * 1.05), xlabel="spp", ylabel="relMSE / best stock OIDN",
           title=f"{_scene_title(mine[0])}: best methods")
    _spp_axis(ax, spps)


def paired_figure(rows: list[ResultRow], styles: dict[str, Style]) -> Figure:
    """The zoomed panel per scene: the relMSE of every method within ``ZOOM_MAX`` x the cell's
    best stock OIDN mode at some spp, over that mode, against spp, with the paired bootstrap 95%
    interval; its ratios above ``ZOOM_MAX`` sit at the top edge; spps at the reference floor
    shaded (no call there)."""
    panels = list(dict.fromkeys((r.scene, r.held_out) for r in rows if r.paired is not None))
    fig, axes = _grid(max(len(panels), 1))
    for ax, key in zip(axes, panels):
        _paired_panel(ax, [r for r in rows if (r.scene, r.held_out) == key], styles)
    for ax in axes[len(panels):]:
        ax.set_visible(False)
    _legend(fig, axes[: max(len(panels), 1)])
    return fig


def trend_figure(nights: list[Night]) -> Figure:
    """relMSE per night, one panel per spp, one line per method (dates in order)."""
    dates = [n.date for n in nights]
    spps = sorted({s.spp for n in nights for s in n.summary})
    methods = list(dict.fromkeys(s.method for n in nights for s in n.summary))
    colors = {m: OKABE_ITO[i % len(OKABE_ITO)] for i, m in enumerate(methods)}
    fig, axes = _grid(max(len(spps), 1))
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
