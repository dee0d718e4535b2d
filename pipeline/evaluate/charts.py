"""Report charts as PNG data URIs (matplotlib, Agg canvas: no display, no global pyplot state).

Rows are averaged over scenes where a chart has no scene axis. Untimed methods (0 s/Mpx, the
noisy input) cannot sit on a log time axis; they are drawn as dashed horizontal lines.
"""
from __future__ import annotations

import base64
import io
from collections import defaultdict

import numpy as np
from matplotlib import colormaps
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure
from matplotlib.ticker import NullLocator

from schemas.report import Night, ResultRow

#: (ResultRow field, axis label, higher is better) of the accuracy-against-speed panels.
SPEED_PANELS = (("relmse", "relMSE", False), ("ssim", "SSIM", True), ("flip", "FLIP (HDR)", False))


def figure_uri(fig: Figure, dpi: int = 100) -> str:
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=dpi)
    return "data:image/png;base64," + base64.b64encode(buf.getvalue()).decode("ascii")


#: Width (inches) kept right of the axes for the legend.
LEGEND_WIDTH = 2.2


def _figure(width: float, height: float) -> Figure:
    """A figure with ``LEGEND_WIDTH`` inches added on the right (fixed margins: cheaper to draw
    than matplotlib's constrained layout)."""
    fig = Figure(figsize=(width + LEGEND_WIDTH, height))
    FigureCanvasAgg(fig)
    fig.subplots_adjust(left=0.6 / (width + LEGEND_WIDTH), right=width / (width + LEGEND_WIDTH), bottom=0.15,
                        top=0.9, wspace=0.35, hspace=0.45)
    return fig


def _legend(fig: Figure, ax) -> None:
    handles, labels = ax.get_legend_handles_labels()
    fig.legend(handles, labels, loc="upper right", fontsize="small", frameon=False)


def method_colors(methods: list[str]) -> dict[str, tuple]:
    """A stable colour per method, in order (tab20, cycling)."""
    cmap = colormaps["tab20"]
    return {m: cmap(i % 20) for i, m in enumerate(methods)}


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


def scene_means(rows: list[ResultRow], spp: int) -> dict[str, dict[str, float]]:
    """Method -> field -> mean over scenes at ``spp``, methods in row order."""
    acc: dict[str, dict[str, list[float]]] = defaultdict(lambda: defaultdict(list))
    for r in rows:
        if r.spp == spp:
            for field in ("relmse", "ssim", "flip", "seconds_per_mpx"):
                acc[r.method][field].append(getattr(r, field))
    return {m: {f: float(np.mean(v)) for f, v in d.items()} for m, d in acc.items()}


def speed_accuracy_uri(rows: list[ResultRow], spp: int, colors: dict[str, tuple]) -> str:
    """One panel per metric: x = seconds per megapixel (log), y = the metric, one point per
    method, the Pareto front as a line."""
    means = scene_means(rows, spp)
    fig = _figure(4.2 * len(SPEED_PANELS), 3.6)
    axes = fig.subplots(1, len(SPEED_PANELS))
    timed = [m for m in means if means[m]["seconds_per_mpx"] > 0]
    for ax, (field, label, higher) in zip(axes, SPEED_PANELS):
        for m in means:
            if m not in timed:
                ax.axhline(means[m][field], color=colors[m], ls="--", lw=1, label=f"{m} (untimed)")
        xs = [means[m]["seconds_per_mpx"] for m in timed]
        ys = [means[m][field] for m in timed]
        for m, x, y in zip(timed, xs, ys):
            ax.scatter([x], [y], color=colors[m], s=36, zorder=3, label=m)
        front = pareto_front(xs, ys, higher)
        if front:
            ax.plot([xs[i] for i in front], [ys[i] for i in front], color="k", lw=1, alpha=0.6, label="Pareto front")
        ax.set(xscale="log", xlabel="seconds per megapixel", ylabel=label, title=f"{label} at {spp} spp")
        if field == "relmse":
            ax.set_yscale("log")
        ax.grid(True, which="both", alpha=0.3)
    _legend(fig, axes[0])
    return figure_uri(fig)


def error_spp_uri(rows: list[ResultRow], colors: dict[str, tuple]) -> str:
    """relMSE against spp, log-log, one panel per scene, one line per method."""
    scenes = list(dict.fromkeys(r.scene for r in rows))
    cols = min(len(scenes), 3)
    nrows = -(-len(scenes) // cols)
    fig = _figure(5.0 * cols, 3.6 * nrows)
    axes = fig.subplots(nrows, cols, squeeze=False).ravel()
    for ax, scene in zip(axes, scenes):
        for method in dict.fromkeys(r.method for r in rows):
            pts = sorted((r.spp, r.relmse) for r in rows if r.scene == scene and r.method == method)
            ax.plot(*zip(*pts), marker="o", ms=3, color=colors[method], label=method)
        spps = sorted({r.spp for r in rows if r.scene == scene})
        ax.set(xscale="log", yscale="log", xlabel="spp", ylabel="relMSE", title=scene)
        ax.set_xticks(spps, [str(s) for s in spps])
        ax.xaxis.set_minor_locator(NullLocator())
        ax.grid(True, which="both", alpha=0.3)
    for ax in axes[len(scenes):]:
        ax.set_visible(False)
    _legend(fig, axes[0])
    return figure_uri(fig)


def trend_uri(nights: list[Night]) -> str:
    """relMSE per night, one panel per spp, one line per method (dates in order)."""
    dates = [n.date for n in nights]
    spps = sorted({s.spp for n in nights for s in n.summary})
    methods = list(dict.fromkeys(s.method for n in nights for s in n.summary))
    colors = method_colors(methods)
    cols = min(len(spps), 3) or 1
    nrows = max(1, -(-len(spps) // cols))
    fig = _figure(4.6 * cols, 3.4 * nrows)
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
    _legend(fig, axes[0])
    return figure_uri(fig)
