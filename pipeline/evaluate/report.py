"""Self-contained HTML report (images as base64 PNG data URIs, no external assets) and JSON report."""
from __future__ import annotations

import base64
import html
import io
from pathlib import Path

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure
from matplotlib.ticker import NullLocator
from PIL import Image

from pipeline.evaluate.run import Strip
from pipeline.evaluate.tonemap import to_srgb8
from schemas.report import EvaluationReport, ResultRow

HTML_NAME = "report.html"
JSON_NAME = "report.json"

_CSS = """
body { font-family: sans-serif; margin: 1.5em; }
table { border-collapse: collapse; margin-bottom: 1.5em; }
td, th { border: 1px solid #bbb; padding: 0.2em 0.6em; text-align: right; }
td.t, th.t { text-align: left; }
.best { font-weight: bold; }
.bad { color: #c00; font-weight: bold; }
.strip { display: flex; gap: 0.5em; margin-bottom: 1em; }
figure { margin: 0; text-align: center; font-size: 0.85em; }
figure img { height: 192px; image-rendering: pixelated; display: block; }
"""


def _png_uri(rgb8: np.ndarray) -> str:
    buf = io.BytesIO()
    Image.fromarray(rgb8).save(buf, format="PNG")
    return "data:image/png;base64," + base64.b64encode(buf.getvalue()).decode("ascii")


def _plot_uri(rows: list[ResultRow]) -> str:
    """relMSE against spp, log-log, one panel per scene, one line per method."""
    scenes = list(dict.fromkeys(r.scene for r in rows))
    cols = min(len(scenes), 4)
    nrows = -(-len(scenes) // cols)
    fig = Figure(figsize=(4.0 * cols, 3.2 * nrows), layout="constrained")
    FigureCanvasAgg(fig)
    axes = fig.subplots(nrows, cols, squeeze=False).ravel()
    for ax, scene in zip(axes, scenes):
        for method in dict.fromkeys(r.method for r in rows):
            pts = sorted((r.spp, r.relmse) for r in rows if r.scene == scene and r.method == method)
            ax.plot(*zip(*pts), marker="o", label=method)
        spps = sorted({r.spp for r in rows if r.scene == scene})
        ax.set(xscale="log", yscale="log", xlabel="spp", ylabel="relMSE", title=scene)
        ax.set_xticks(spps, [str(s) for s in spps])
        ax.xaxis.set_minor_locator(NullLocator())
        ax.grid(True, which="both", alpha=0.3)
        ax.legend(fontsize="small")
    for ax in axes[len(scenes) :]:
        ax.set_visible(False)
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=100)
    return "data:image/png;base64," + base64.b64encode(buf.getvalue()).decode("ascii")


def _table(rows: list[ResultRow]) -> str:
    best: dict[tuple[str, int], float] = {}
    for r in rows:
        best[(r.scene, r.spp)] = min(best.get((r.scene, r.spp), np.inf), r.relmse)
    head = (
        "<tr><th class=t>method</th><th class=t>scene</th><th>spp</th><th>relMSE</th><th>MAPE</th>"
        "<th>SSIM</th><th>PSNR (dB)</th><th>s / Mpx</th><th>items</th><th>non-finite</th></tr>"
    )
    body = []
    for r in rows:
        rel = "best" if r.relmse == best[(r.scene, r.spp)] else ""
        bad = "<td>0</td>"
        if r.nonfinite_items:
            bad = f"<td class=bad>{r.nonfinite_values} values, {r.nonfinite_items} of {r.n_items} items</td>"
        body.append(
            f"<tr><td class=t>{html.escape(r.method)}</td><td class=t>{html.escape(r.scene)}</td>"
            f"<td>{r.spp}</td><td class='{rel}'>{r.relmse:.4g}</td><td>{r.mape:.4g}</td>"
            f"<td>{r.ssim:.4f}</td><td>{r.psnr:.2f}</td>"
            f"<td>{r.seconds_per_mpx:.3g}</td><td>{r.n_items}</td>{bad}</tr>"
        )
    return "<table>" + head + "".join(body) + "</table>"


def _figure(img: np.ndarray, caption: str) -> str:
    """One labelled image; ``caption`` is HTML."""
    img_tag = f"<img src='{_png_uri(to_srgb8(img))}' alt=''>"
    return f"<figure>{img_tag}<figcaption>{caption}</figcaption></figure>"


def _strip(strip: Strip) -> str:
    """noisy | other methods in order | reference, each with its relMSE."""
    names = sorted(strip.outputs, key=lambda n: n != "noisy")
    cells = [_figure(strip.outputs[n], f"{html.escape(n)}<br>relMSE {strip.relmse[n]:.4g}") for n in names]
    cells.append(_figure(strip.reference, "reference<br>&nbsp;"))
    title = f"item {strip.item} ({html.escape(strip.scene)}), {strip.spp} spp"
    return f"<h3>{title}</h3><div class=strip>{''.join(cells)}</div>"


def render_html(report: EvaluationReport, strips: list[Strip]) -> str:
    """The report page as one self-contained HTML string."""
    model = html.escape(report.model) if report.model is not None else "none"
    items = ", ".join(str(i) for i in report.items)
    plot = f"<img src='{_plot_uri(report.results)}' alt='relMSE against spp'>" if report.results else ""
    return (
        "<!DOCTYPE html><html><head><meta charset='utf-8'>"
        f"<title>Evaluation: {html.escape(report.variant)}</title>"
        f"<style>{_CSS}</style></head><body>"
        f"<h1>Evaluation report</h1><p>store: <code>{html.escape(report.store)}</code><br>"
        f"model: <code>{model}</code><br>variant: <code>{html.escape(report.variant)}</code><br>"
        f"items ({len(report.items)}): {items}</p>"
        "<p>relMSE and MAPE on linear HDR values; SSIM and PSNR on clip(x, 0, 1)^(1/2.2). "
        "Bold: lowest relMSE per scene and spp. Images: exposure 1, clamped, sRGB; magenta = non-finite.</p>"
        f"<h2>Results</h2>{_table(report.results)}<h2>relMSE against spp</h2>{plot}"
        f"<h2>Images</h2>{''.join(_strip(s) for s in strips)}</body></html>"
    )


def write_report(report: EvaluationReport, strips: list[Strip], out_dir: str) -> tuple[str, str]:
    """Write ``report.html`` and ``report.json`` (``EvaluationReport`` JSON) into ``out_dir``
    (created if needed). Returns (html_path, json_path)."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    html_path, json_path = out / HTML_NAME, out / JSON_NAME
    html_path.write_text(render_html(report, strips), encoding="utf-8")
    json_path.write_text(report.model_dump_json(indent=2), encoding="utf-8")
    return str(html_path), str(json_path)
