"""Self-contained HTML report (images as base64 PNG data URIs, no external assets) and JSON report."""
from __future__ import annotations

import base64
import html
import io
from pathlib import Path

import numpy as np
from PIL import Image

from pipeline.core import atomic
from pipeline.core.tonemap import to_srgb8
from pipeline.evaluate.charts import error_spp_uri, method_colors, speed_accuracy_uri
from pipeline.evaluate.crops import worst_window
from pipeline.evaluate.metrics import relmse
from pipeline.evaluate.run import Strip, finite
from pipeline.evaluate.summary import format_cell, headline, stability_line
from schemas.report import EvaluationReport, ResultRow, StabilityRow
from schemas.run import EvaluationConfig

HTML_NAME = "report.html"
JSON_NAME = "report.json"
DEFAULT_CROP = EvaluationConfig().crop_size

_CSS = """
body { font-family: sans-serif; margin: 1.5em; }
table { border-collapse: collapse; margin-bottom: 1.5em; font-size: 0.9em; }
td, th { border: 1px solid #bbb; padding: 0.2em 0.5em; text-align: right; }
td.t, th.t { text-align: left; }
.best { font-weight: bold; }
.bad { color: #c00; font-weight: bold; }
.strip { display: flex; flex-wrap: wrap; gap: 0.5em; margin-bottom: 1em; }
figure { margin: 0; text-align: center; font-size: 0.8em; }
figure img { width: 128px; image-rendering: pixelated; display: block; }
img.chart { max-width: 100%; }
"""


def _esc(s: object) -> str:
    return html.escape(str(s))


def _png_uri(rgb8: np.ndarray) -> str:
    buf = io.BytesIO()
    Image.fromarray(rgb8).save(buf, format="PNG")
    return "data:image/png;base64," + base64.b64encode(buf.getvalue()).decode("ascii")


def _num(v: float | None, fmt: str) -> str:
    return "n/a" if v is None else format(v, fmt)


def _meta(report: EvaluationReport) -> str:
    models = ", ".join(f"{_esc(n)} = <code>{_esc(p)}</code>" for n, p in report.models.items()) or "none"
    m = report.metrics
    settings = ""
    if m is not None:
        start, stop, count = m.flip_exposures
        settings = (f"<br>metrics: per-image trimmed means, {m.trim:.2%} of per-pixel values dropped at each end; "
                    f"HDR-FLIP exposures {start:g} to {stop:g} stops ({count}), {m.flip_ppd:g} ppd")
    return (f"<p>store: <code>{_esc(report.store)}</code><br>models: {models}<br>"
            f"variant: <code>{_esc(report.variant)}</code><br>host: {_esc(report.host or 'unknown')}<br>"
            f"items ({len(report.items)}): {', '.join(str(i) for i in report.items)}{settings}</p>")


def _headline(report: EvaluationReport) -> str:
    h = headline(report)
    head = "<tr><th>spp</th>" + "".join(f"<th>{_esc(m)}</th>" for m in h.methods) + "<th class=t>best</th></tr>"
    body = []
    for spp in h.spps:
        cells = "".join(f"<td>{format_cell(*h.cells[(m, spp)]) if (m, spp) in h.cells else 'n/a'}</td>"
                        for m in h.methods)
        name, err = h.best[spp]
        body.append(f"<tr><td>{spp}</td>{cells}<td class=t>{_esc(name)} ({err:.4g})</td></tr>")
    return f"<table>{head}{''.join(body)}</table><p>{_esc(stability_line(report))}</p>"


def _results(rows: list[ResultRow]) -> str:
    best: dict[tuple[str, int], float] = {}
    for r in rows:
        best[(r.scene, r.spp)] = min(best.get((r.scene, r.spp), np.inf), r.relmse)
    head = ("<tr><th class=t>method</th><th class=t>scene</th><th>spp</th><th>relMSE</th><th>MSE</th><th>MAPE</th>"
            "<th>SSIM</th><th>PSNR (dB)</th><th>FLIP</th><th>bias relMSE</th><th>variance relMSE</th>"
            "<th>s / Mpx</th><th>items</th><th>non-finite</th></tr>")
    body = []
    for r in rows:
        rel = "best" if r.relmse == best[(r.scene, r.spp)] else ""
        bad = "<td>0</td>"
        if r.nonfinite_items:
            bad = f"<td class=bad>{r.nonfinite_values} values, {r.nonfinite_items} of {r.n_items} items</td>"
        body.append(
            f"<tr><td class=t>{_esc(r.method)}</td><td class=t>{_esc(r.scene)}</td><td>{r.spp}</td>"
            f"<td class='{rel}'>{r.relmse:.4g}</td><td>{r.mse:.4g}</td><td>{r.mape:.4g}</td><td>{r.ssim:.4f}</td>"
            f"<td>{r.psnr:.2f}</td><td>{r.flip:.4f}</td><td>{_num(r.bias_relmse, '.4g')}</td>"
            f"<td>{_num(r.variance_relmse, '.4g')}</td><td>{r.seconds_per_mpx:.3g}</td><td>{r.n_items}</td>{bad}</tr>"
        )
    return "<table>" + head + "".join(body) + "</table>"


def _figure(img: np.ndarray, caption: str) -> str:
    """One labelled image; ``caption`` is HTML."""
    return f"<figure><img src='{_png_uri(to_srgb8(img))}' alt=''><figcaption>{caption}</figcaption></figure>"


def _crops(strip: Strip, size: int) -> str:
    """The worst window of the noisy input: noisy | other methods in order | reference, each with
    its relMSE over the crop."""
    names = sorted(strip.outputs, key=lambda n: n != "noisy")
    y0, y1, x0, x1 = worst_window(strip.outputs.get("noisy", strip.reference), strip.reference, size)
    ref = strip.reference[y0:y1, x0:x1]
    cells = [_figure(strip.outputs[n][y0:y1, x0:x1],
                     f"{_esc(n)}<br>relMSE {relmse(finite(strip.outputs[n][y0:y1, x0:x1]), ref):.4g}")
             for n in names]
    cells.append(_figure(ref, "reference<br>&nbsp;"))
    title = f"item {strip.item} ({_esc(strip.scene)}), {strip.spp} spp, crop y {y0}:{y1}, x {x0}:{x1}"
    return f"<h3>{title}</h3><div class=strip>{''.join(cells)}</div>"


def _stability_cell(r: StabilityRow) -> str:
    if r.crashed:
        return f"<td class=bad title='{_esc(r.error)}'>crashed: {_esc(r.error)}</td>"
    text = f"{r.relmse:.3g} ({r.seconds_per_mpx:.3g} s/Mpx)"
    if r.nonfinite:
        return f"<td class=bad>{text}<br>{r.nonfinite} non-finite</td>"
    return f"<td>{text}</td>"


def _stability(report: EvaluationReport) -> str:
    if not report.stability:
        return "<p>Not run.</p>"
    cases = list(dict.fromkeys(r.case for r in report.stability))
    methods = list(dict.fromkeys(r.method for r in report.stability))
    cell = {(r.method, r.case): r for r in report.stability}
    head = "<tr><th class=t>method</th>" + "".join(f"<th>{_esc(c)}</th>" for c in cases) + "</tr>"
    body = "".join(
        f"<tr><td class=t>{_esc(m)}</td>"
        + "".join(_stability_cell(cell[(m, c)]) if (m, c) in cell else "<td>n/a</td>" for c in cases) + "</tr>"
        for m in methods)
    notes = "".join(f"<li><b>{_esc(c.name)}</b> ({c.spp} spp): {_esc(c.description)}</li>" for c in report.stress_cases)
    return (f"<p>Cells: relMSE (linear, non-finite output counted then zeroed) and warm time; red: crashed or "
            f"non-finite output.</p><table>{head}{body}</table><ul>{notes}</ul>")


def _selection(report: EvaluationReport) -> str:
    if not report.model_selection:
        return "<p>Not run (enable <code>evaluation.model_sweep</code>).</p>"
    head = ("<tr><th class=t>scene</th><th class=t>model</th><th>blocks</th><th>channels</th><th>kernel</th>"
            "<th>params</th><th>GFLOP / Mpx</th><th>val relMSE</th><th class=t>chosen</th></tr>")
    body = "".join(
        f"<tr><td class=t>{_esc(r.scene)}</td><td class=t>{_esc(r.model)}</td><td>{r.blocks}</td><td>{r.channels}</td>"
        f"<td>{r.kernel_size}</td><td>{r.params}</td><td>{r.flops_per_mpx / 1e9:.3g}</td><td>{r.val_relmse:.4g}</td>"
        f"<td class='t{' best' if r.chosen else ''}'>{'chosen' if r.chosen else ''}</td></tr>"
        for r in report.model_selection)
    tol = report.selection_tolerance
    rule = f" (within {tol:.0%} of the best validation relMSE)" if tol is not None else ""
    return f"<p>Per scene the smallest model by FLOPs{rule}.</p><table>{head}{body}</table>"


def _methods(report: EvaluationReport) -> str:
    head = ("<tr><th class=t>method</th><th class=t>family</th><th class=t>device</th><th>params</th>"
            "<th>GFLOP / Mpx</th><th class=t>source</th></tr>")
    body = "".join(
        f"<tr><td class=t>{_esc(m.name)}</td><td class=t>{_esc(m.family)}</td><td class=t>{_esc(m.device)}</td>"
        f"<td>{_num(m.params, 'd')}</td><td>{_num(None if m.flops_per_mpx is None else m.flops_per_mpx / 1e9, '.3g')}"
        f"</td><td class=t>{_esc(m.source or '')}</td></tr>" for m in report.methods)
    return f"<table>{head}{body}</table>"


def render_html(report: EvaluationReport, strips: list[Strip], crop_size: int = DEFAULT_CROP) -> str:
    """The report page as one self-contained HTML string."""
    colors = method_colors(list(dict.fromkeys(r.method for r in report.results)))
    spps = sorted({r.spp for r in report.results})
    speed = "".join(f"<img class=chart src='{speed_accuracy_uri(report.results, s, colors)}' "
                    f"alt='accuracy against speed at {s} spp'>" for s in spps)
    plot = (f"<img class=chart src='{error_spp_uri(report.results, colors)}' alt='relMSE against spp'>"
            if report.results else "")
    return (
        "<!DOCTYPE html><html><head><meta charset='utf-8'>"
        f"<title>Evaluation: {_esc(report.variant)}</title>"
        f"<style>{_CSS}</style></head><body>"
        f"<h1>Evaluation report</h1>{_meta(report)}"
        "<p>relMSE, MSE and MAPE on linear HDR values; SSIM and PSNR on clip(x, 0, 1)^(1/2.2); FLIP in HDR mode. "
        "Bold: lowest relMSE per scene and spp. Images: exposure 1, clamped, sRGB; magenta = non-finite.</p>"
        f"<h2>Headline</h2>{_headline(report)}"
        f"<h2>Accuracy against speed</h2>{speed}<h2>relMSE against spp</h2>{plot}"
        f"<h2>Results</h2>{_results(report.results)}"
        f"<h2>Crops</h2>{''.join(_crops(s, crop_size) for s in strips)}"
        f"<h2>Stability</h2>{_stability(report)}"
        f"<h2>Model size</h2>{_selection(report)}"
        f"<h2>Methods</h2>{_methods(report)}</body></html>"
    )


def write_report(report: EvaluationReport, strips: list[Strip], out_dir: str,
                 crop_size: int = DEFAULT_CROP) -> tuple[str, str]:
    """Write ``report.html`` and ``report.json`` (``EvaluationReport`` JSON) into ``out_dir``
    (created if needed). Returns (html_path, json_path)."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    html_path, json_path = out / HTML_NAME, out / JSON_NAME
    atomic.write_text(html_path, render_html(report, strips, crop_size))
    atomic.write_text(json_path, report.model_dump_json(indent=2))
    return str(html_path), str(json_path)
