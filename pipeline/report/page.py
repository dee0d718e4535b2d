"""Self-contained HTML report (images as base64 PNG data URIs, no external assets) and JSON report."""
from __future__ import annotations

import base64
import html
import io
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from PIL import Image

from pipeline.core import atomic
from pipeline.core.tonemap import to_srgb8
from pipeline.report.charts import (
    error_spp_figure,
    figure_uri,
    method_styles,
    paired_figure,
    speed_accuracy_figure,
)
from pipeline.report.crops import ERROR_MAP_RANGE, error_map, worst_window
from pipeline.report.summary import (
    WORSE_MARK,
    choice_line,
    format_best,
    format_cell,
    format_time,
    headline,
    stability_line,
    summary_rows,
    verdict_counts,
)
from pipeline.score.method import finite
from pipeline.score.metrics import relmse
from schemas.report import (
    ALL_SCENES,
    NORMAL_FACTOR,
    VERDICTS,
    EvaluationReport,
    MethodInfo,
    ResultRow,
    StabilityRow,
)
from schemas.run import EvaluationConfig


@dataclass
class Strip:
    """One item at one total spp, for the report's crops. ``outputs``: method name -> (H, W, 3)
    raw output (non-finite values kept), in method order; ``reference``: (H, W, 3). All linear
    HDR."""

    item: int
    scene: str
    held_out: bool
    spp: int
    outputs: dict[str, np.ndarray]
    reference: np.ndarray


HTML_NAME = "report.html"
JSON_NAME = "report.json"
DEFAULT_CROP = EvaluationConfig().crop_size
#: Background colour of each stability verdict in the matrix.
VERDICT_COLORS = {"ok": "#d9f2d9", "degraded": "#ffe0b3", "non-finite": "#ffc2c2", "not applicable": "#e6e6e6",
                  "crashed": "#ff8080"}

_CSS = """
body { font-family: sans-serif; margin: 1.5em; max-width: 1360px; }
table { border-collapse: collapse; margin-bottom: 1.5em; font-size: 0.8em; }
td, th { border: 1px solid #bbb; padding: 0.15em 0.35em; text-align: right; }
th { max-width: 7em; }
td.t, th.t { text-align: left; }
td.m { text-align: left; white-space: nowrap; }
.best { font-weight: bold; }
.bad { color: #c00; font-weight: bold; }
.floor { color: #777; font-style: italic; }
.model { background: #fff3f3; }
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


def _scene(scene: str, held_out: bool) -> str:
    if held_out:
        return f"{scene} (held out)"
    return "all test scenes" if scene == ALL_SCENES else scene


def _meta(report: EvaluationReport) -> str:
    models = ", ".join(f"{_esc(n)} = <code>{_esc(p)}</code>" for n, p in report.models.items()) or "none"
    m, t = report.metrics, report.timing
    settings = ""
    if m is not None:
        start, stop, count = m.flip_exposures
        settings = (f"<br>metrics: per-image trimmed means, {m.trim:.2%} of per-pixel values dropped at each end; "
                    f"HDR-FLIP exposures {start:g} to {stop:g} stops ({count}), {m.flip_ppd:g} ppd")
    timing = ""
    if t is not None:
        timing = (f"<br>timing: every method the same way on one {t.width} x {t.height} input ({_esc(t.source)}, "
                  f"{t.spp} spp): {t.warmup} untimed warm-up run, then the median and interquartile range of "
                  f"{t.repeats} runs, after every method ran on every evaluation input; {t.threads or 'default'} "
                  "CPU threads (torch, OIDN) for every method")
    notes = "".join(f"<br><b>note:</b> {_esc(n)}" for n in report.notes)
    return (f"<p>store: <code>{_esc(report.store)}</code><br>models: {models}<br>"
            f"variant: <code>{_esc(report.variant)}</code><br>host: {_esc(report.host or 'unknown')}"
            f"{timing}{settings}{notes}</p>")


def _items(report: EvaluationReport) -> str:
    """Which items are in which split, with their references and noise floors."""
    head = ("<tr><th>item</th><th class=t>split</th><th class=t>scene</th><th>reference spp</th>"
            "<th>noise floor (relMSE)</th><th class=t>floor estimated from</th></tr>")
    body = "".join(
        f"<tr><td>{i.index}</td><td class=t>{'test, held out' if i.held_out else _esc(i.split)}</td>"
        f"<td class=t>{_esc(i.scene)}</td><td>{_num(i.reference_spp, 'd')}</td><td>{i.noise_floor:.3g}</td>"
        f"<td class=t>{_esc(i.floor_source)}</td></tr>" for i in report.items)
    chosen = ", ".join(str(i) for i in report.selection_items)
    selection = (f"<p>Model-size selection used the validation items {chosen} only; nothing reported here was "
                 "selected on.</p>" if report.selection_items else "")
    return f"<table>{head}{body}</table>{selection}"


def _headline(report: EvaluationReport) -> str:
    h = headline(report)
    head = "<tr><th>spp</th>" + "".join(f"<th>{_esc(m)}" + (f"<br><small>{_esc(h.roles[m])}</small>" if m in h.roles
                                                             else "") + "</th>" for m in h.methods)
    head += "<th class=t>best</th></tr>"
    body = []
    for spp in h.spps:
        cells = "".join(_cell(h.cells.get((m, spp)), format_cell) for m in h.methods)
        body.append(f"<tr><td>{spp}</td>{cells}<td class=t>{_esc(format_best(h.best[spp]))}</td></tr>")
    times = "".join(_cell(h.cells.get((m, h.spps[0])), format_time) for m in h.methods) if h.spps else ""
    body.append(f"<tr><td>s/Mpx</td>{times}<td></td></tr>")
    failures = "".join(f"<li class=bad>{_esc(f)}</li>" for f in report.failures)
    return (f"<p>Test items, {_esc(_scene(h.scene, False))}: mean relMSE; in brackets the ratio to the cell's best "
            "stock OIDN mode with its paired bootstrap 95% interval (items, then tiles within them, resampled) and "
            "the call: win or loss only where the interval of the difference excludes 0, <i>at floor</i> where the "
            "reference's own error is above 10% of the best method's (neither win nor loss). "
            f"<span class=bad>{WORSE_MARK}</span>: worse than the noisy input (a failure). Last row: median seconds "
            f"per megapixel (interquartile range).</p><table>{head}{''.join(body)}</table>"
            f"<p>{_esc(stability_line(report))}</p>" + (f"<p>Failures:</p><ul>{failures}</ul>" if failures else ""))


def _cell(row: ResultRow | None, text) -> str:
    """A headline cell: ``text(row)``, red where the method is worse than the noisy input."""
    if row is None:
        return "<td>n/a</td>"
    return f"<td{' class=bad' if row.worse_than_noisy else ''}>{_esc(text(row))}</td>"


def _paired_cell(r: ResultRow) -> str:
    p = r.paired
    if p is None or p.call == "reference":
        return f"<td>{'reference' if p else 'n/a'}</td>"
    cls = " class=floor" if p.call == "at floor" else ""
    return f"<td{cls}>{p.ratio:.3g}x [{p.ratio_ci95[0]:.3g}, {p.ratio_ci95[1]:.3g}] {p.call}</td>"


def _flags(r: ResultRow) -> str:
    flags = [f"{WORSE_MARK} worse than noisy"] if r.worse_than_noisy else []
    if r.nonfinite_items:
        flags.append(f"{r.nonfinite_values} values, {r.nonfinite_items} of {r.n_items} items non-finite")
    return f"<td class='t bad'>{'; '.join(flags)}</td>" if flags else "<td></td>"


def _results(rows: list[ResultRow], families: dict[str, str], labels: dict[str, str]) -> str:
    head = ("<tr><th class=t>method</th><th class=t>scene</th><th>spp</th><th>relMSE</th><th>floor-corrected</th>"
            "<th>min to max</th><th>90% interval</th><th>noise floor</th><th>vs best OIDN (95%)</th><th>MSE</th>"
            "<th>MAPE</th><th>SSIM</th><th>PSNR (dB)</th><th>FLIP</th><th>bias / variance relMSE</th>"
            "<th>s / Mpx (IQR)</th><th>items</th><th class=t>flags</th></tr>")
    body = []
    for r in rows:
        ci = "n/a" if r.relmse_ci90 is None else f"{r.relmse_ci90[0]:.3g} to {r.relmse_ci90[1]:.3g}"
        cls = " class=model" if families.get(r.method) == "model" else ""
        split = "n/a" if r.bias_relmse is None else f"{r.bias_relmse:.3g} / {_num(r.variance_relmse, '.3g')}"
        body.append(
            f"<tr{cls}><td class=m>{_esc(labels.get(r.method, r.method))}</td>"
            f"<td class=m>{_esc(_scene(r.scene, r.held_out))}</td><td>{r.spp}</td>"
            f"<td{' class=bad' if r.worse_than_noisy else ''}>{r.relmse:.4g}</td>"
            f"<td>{_num(r.relmse_corrected, '.4g')}</td><td>{r.relmse_min:.3g} to {r.relmse_max:.3g}</td>"
            f"<td>{ci}</td><td{' class=floor' if r.at_floor else ''}>{r.noise_floor:.3g}"
            f"{' at floor' if r.at_floor else ''}</td>{_paired_cell(r)}"
            f"<td>{r.mse:.3g}</td><td>{r.mape:.3g}</td><td>{r.ssim:.4f}</td><td>{r.psnr:.2f}</td><td>{r.flip:.4f}</td>"
            f"<td>{split}</td><td>{_esc(format_time(r))}</td><td>{r.n_items}</td>{_flags(r)}</tr>")
    return ("<p>Floor-corrected: each pixel's reference error (estimated from independent halves) taken out. "
            "<i>At floor</i>: the cell's noise floor is above 10% of its best floor-corrected relMSE; no call is made "
            "there. Vs best OIDN: ratio of mean relMSEs to the cell's best stock OIDN mode, paired bootstrap 95% "
            "interval, call. Min, max and the bootstrap 90% interval of the mean are over the row's items. "
            f"<span class=bad>{WORSE_MARK}</span>: worse than the noisy input.</p>"
            f"<table>{head}{''.join(body)}</table>")


def _per_item(report: EvaluationReport) -> str:
    """relMSE of every method on every item and spp, one row per (item, spp); a value above the
    noisy input's on that item is marked."""
    methods = list(dict.fromkeys(r.method for r in report.per_item))
    inputs = {m.name for m in report.methods if m.family == "input"}
    floors = {(i.held_out, i.scene, i.index): i.noise_floor for i in report.items}
    cell = {(r.held_out, r.scene, r.item, r.spp, r.method): r.relmse for r in report.per_item}
    keys = list(dict.fromkeys((r.held_out, r.item, r.scene, r.spp) for r in report.per_item))

    def td(key: tuple, method: str) -> str:
        value = cell[(*key, method)]
        base = [cell.get((*key, m)) for m in inputs if m != method]
        worse = any(b is not None and value > b * (1 + 1e-6) for b in base)
        return f"<td class=bad>{value:.4g} {WORSE_MARK}</td>" if worse else f"<td>{value:.4g}</td>"

    head = ("<tr><th>item</th><th class=t>scene</th><th>spp</th><th>noise floor</th>"
            + "".join(f"<th>{_esc(m).replace('-', '-<wbr>')}</th>" for m in methods) + "</tr>")
    body = "".join(
        f"<tr><td>{item}</td><td class=t>{_esc(_scene(scene, held))}</td><td>{spp}</td>"
        f"<td>{floors[(held, scene, item)]:.3g}</td>"
        + "".join(td((held, scene, item, spp), m) for m in methods) + "</tr>"
        for held, item, scene, spp in keys)
    return f"<p>relMSE per item; {WORSE_MARK}: worse than the noisy input on that item.</p><table>{head}{body}</table>"


def _figure(images: list[np.ndarray], caption: str) -> str:
    """Labelled images (uint8 RGB), one above the other; ``caption`` is HTML."""
    tags = "".join(f"<img src='{_png_uri(img)}' alt=''>" for img in images)
    return f"<figure>{tags}<figcaption>{caption}</figcaption></figure>"


def _crops(strip: Strip, size: int) -> str:
    """The worst window of the noisy input: noisy | other methods in order | reference, each with
    its relMSE over the crop and, below it, its error heat map."""
    names = sorted(strip.outputs, key=lambda n: n != "noisy")
    y0, y1, x0, x1 = worst_window(strip.outputs.get("noisy", strip.reference), strip.reference, size)
    ref = strip.reference[y0:y1, x0:x1]
    crops = {n: strip.outputs[n][y0:y1, x0:x1] for n in names}
    cells = [_figure([to_srgb8(c), error_map(finite(c), ref)], f"{_esc(n)}<br>relMSE {relmse(finite(c), ref):.4g}")
             for n, c in crops.items()]
    cells.append(_figure([to_srgb8(ref)], "reference<br>&nbsp;"))
    title = (f"item {strip.item} ({_esc(_scene(strip.scene, strip.held_out))}), {strip.spp} spp, "
             f"crop y {y0}:{y1}, x {x0}:{x1}")
    return f"<h3>{title}</h3><div class=strip>{''.join(cells)}</div>"


def _stability_cell(r: StabilityRow) -> str:
    value = "" if r.relmse is None else f"<br>relMSE {r.relmse:.3g}"
    detail = f"<br><small>{_esc(r.detail)}</small>" if r.detail else ""
    return (f"<td class=t style='background:{VERDICT_COLORS[r.verdict]}' title='{_esc(r.detail or r.verdict)}'>"
            f"<b>{_esc(r.verdict)}</b>{value}{detail}</td>")


def _stability(report: EvaluationReport) -> str:
    if not report.stability:
        return "<p>Not run.</p>"
    cases = list(dict.fromkeys(r.case for r in report.stability))
    methods = list(dict.fromkeys(r.method for r in report.stability))
    cell = {(r.method, r.case): r for r in report.stability}
    inputs = {r.case: r.input_relmse for r in report.stability}
    head = ("<tr><th class=t>method</th>" + "".join(f"<th>{_esc(c)}<br><small>input relMSE {inputs[c]:.3g}</small>"
                                                     "</th>" for c in cases) + "</tr>")
    labels = {m.name: m.label for m in report.methods}
    body = "".join(
        f"<tr><td class=m>{_esc(labels.get(m, m))}</td>"
        + "".join(_stability_cell(cell[(m, c)]) if (m, c) in cell else "<td>n/a</td>" for c in cases) + "</tr>"
        for m in methods)
    counts = verdict_counts(report)
    summary_head = "<tr><th class=t>method</th>" + "".join(f"<th>{v}</th>" for v in VERDICTS) + "</tr>"
    summary = "".join(f"<tr><td class=m>{_esc(labels.get(m, m))}</td>"
                      + "".join(f"<td>{c[v]}</td>" for v in VERDICTS) + "</tr>" for m, c in counts.items())
    notes = "".join(f"<li><b>{_esc(c.name)}</b> ({c.spp} spp): {_esc(c.description)}</li>" for c in report.stress_cases)
    legend = " ".join(f"<span style='background:{VERDICT_COLORS[v]};padding:0 .4em'>{v}</span>" for v in VERDICTS)
    return (f"<p>{_esc(stability_line(report))}</p><p>Verdicts: {legend}. Degraded: relMSE above the noisy input's "
            f"on that case, or above {NORMAL_FACTOR:g}x the method's own relMSE on normal items at that spp, or a "
            "black/constant output where the reference is not. The noisy row is the input itself.</p>"
            f"<table>{head}{body}</table><table>{summary_head}{summary}</table><ul>{notes}</ul>")


def _choice(report: EvaluationReport) -> str:
    if not report.model_choice:
        return ("<p>Not run: it needs two or more trained models (<code>evaluation.models</code>) and validation "
                "items.</p>")
    head = ("<tr><th class=t>scene</th><th class=t>model</th><th>validation relMSE</th><th>s / Mpx</th>"
            "<th>test relMSE</th><th class=t>chosen</th></tr>")
    body = "".join(
        f"<tr><td class=t>{_esc(_scene(r.scene, False))}</td><td class=t>{_esc(r.model)}</td>"
        f"<td>{r.val_relmse:.4g}</td><td>{r.s_per_mpx:.3g}</td><td>{_num(r.test_relmse, '.4g')}</td>"
        f"<td class='t{' best' if r.chosen else ''}'>{'chosen' if r.chosen else ''}</td></tr>"
        for r in report.model_choice)
    return (f"<p>{_esc(choice_line(report))} Chosen on validation items; the test relMSE is reported only. Time: "
            f"the report's timing, each model in the engine that runs it.</p><table>{head}{body}</table>")


def _selection(report: EvaluationReport) -> str:
    if not report.model_selection:
        return "<p>Not run (enable <code>evaluation.model_sweep</code>).</p>"
    head = ("<tr><th class=t>scene</th><th class=t>model</th><th>blocks</th><th>channels</th><th>kernel</th>"
            "<th>params</th><th>GFLOP / Mpx</th><th>validation relMSE</th><th>test relMSE</th>"
            "<th class=t>chosen</th></tr>")
    body = "".join(
        f"<tr><td class=t>{_esc(_scene(r.scene, False))}</td><td class=t>{_esc(r.model)}</td><td>{r.blocks}</td>"
        f"<td>{r.channels}</td><td>{r.kernel_size}</td><td>{r.params}</td><td>{r.flops_per_mpx / 1e9:.3g}</td>"
        f"<td>{r.val_relmse:.4g}</td><td>{_num(r.test_relmse, '.4g')}</td>"
        f"<td class='t{' best' if r.chosen else ''}'>{'chosen' if r.chosen else ''}</td></tr>"
        for r in report.model_selection)
    tol = report.selection_tolerance
    rule = f" within {tol:.0%} of the best validation relMSE" if tol is not None else ""
    return (f"<p>A learning-speed study, not the choice of a model: models of each size trained from scratch for "
            f"the same steps; per scene the smallest by FLOPs{rule} on validation items (the test relMSE is reported "
            f"only). What a scene runs is chosen among trained models above.</p><table>{head}{body}</table>")


def _methods(report: EvaluationReport) -> str:
    head = ("<tr><th class=t>method</th><th class=t>identical modes</th><th class=t>family</th>"
            "<th class=t>device</th><th>params</th><th>GFLOP / Mpx</th><th class=t>source</th></tr>")
    body = "".join(
        f"<tr><td class=t>{_esc(m.name)}</td><td class=t>{_esc(', '.join(m.same_as))}</td>"
        f"<td class=t>{_esc(m.family)}</td><td class=t>{_esc(m.device)}</td><td>{_num(m.params, 'd')}</td>"
        f"<td>{_num(None if m.flops_per_mpx is None else m.flops_per_mpx / 1e9, '.3g')}</td>"
        f"<td class=t>{_esc(m.source or '')}</td></tr>" for m in report.methods)
    return ("<p>Modes whose outputs were identical on every input (to float tolerance) are one method, reported "
            f"under the first name.</p><table>{head}{body}</table>")


def render_html(report: EvaluationReport, strips: list[Strip], crop_size: int = DEFAULT_CROP) -> str:
    """The report page as one self-contained HTML string."""
    known = {m.name for m in report.methods}
    styles = method_styles(report.methods + [MethodInfo(name=n, family="unknown", device="unknown")
                                             for n in dict.fromkeys(r.method for r in report.results)
                                             if n not in known])
    spps = sorted({r.spp for r in summary_rows(report.results)})
    speed = "".join(f"<img class=chart src='{figure_uri(speed_accuracy_figure(report.results, s, styles))}' "
                    f"alt='accuracy against speed at {s} spp'>" for s in spps)
    plot = (f"<img class=chart src='{figure_uri(error_spp_figure(report.results, styles))}' alt='relMSE against spp'>"
            if report.results else "")
    if any(r.paired is not None for r in report.results):
        plot += (f"<h3>The best methods, zoomed: relMSE over the best stock OIDN mode</h3><img class=chart "
                 f"src='{figure_uri(paired_figure(report.results, styles))}' alt='relMSE over the best OIDN mode'>")
    families = {m.name: m.family for m in report.methods}
    labels = {m.name: m.label for m in report.methods}
    return (
        "<!DOCTYPE html><html><head><meta charset='utf-8'>"
        f"<title>Evaluation: {_esc(report.variant)}</title>"
        f"<style>{_CSS}</style></head><body>"
        f"<h1>Evaluation report</h1>{_meta(report)}"
        "<p>relMSE, MSE and MAPE on linear HDR values; SSIM and PSNR on clip(x, 0, 1)^(1/2.2); FLIP in HDR mode. "
        "Images: exposure 1, clamped, sRGB; magenta = non-finite.</p>"
        f"<h2>Items</h2>{_items(report)}"
        f"<h2>Headline</h2>{_headline(report)}"
        f"<h2>Accuracy against speed</h2>{speed}<h2>relMSE against spp</h2>{plot}"
        f"<h2>Results</h2>{_results(report.results, families, labels)}"
        f"<h2>Per item</h2>{_per_item(report)}"
        f"<h2>Crops</h2><p>Under each crop its error map: per-pixel relative squared error, log scale "
        f"{ERROR_MAP_RANGE[0]:g} (black) to {ERROR_MAP_RANGE[1]:g} (yellow).</p>"
        f"{''.join(_crops(s, crop_size) for s in strips)}"
        f"<h2>Stability</h2>{_stability(report)}"
        f"<h2>Model per scene</h2>{_choice(report)}"
        f"<h2>Model size (learning-speed study)</h2>{_selection(report)}"
        f"<h2>Methods</h2>{_methods(report)}</body></html>"
    )


def write_report(report: EvaluationReport, strips: list[Strip], out_dir: str,
                 crop_size: int = DEFAULT_CROP) -> tuple[str, str]:
    """Write ``report.html`` and ``report.json`` (``EvaluationReport`` JSON) into ``out_dir``
    (created if needed), each atomically. Returns (html_path, json_path)."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    html_path, json_path = out / HTML_NAME, out / JSON_NAME
    atomic.write_text(html_path, render_html(report, strips, crop_size))
    atomic.write_text(json_path, report.model_dump_json(indent=2))
    return str(html_path), str(json_path)
