"""Nightly history: every night's report kept under one directory, a JSON index and an HTML page.

Layout of ``history_dir``::

    history.json              History: one Night per date, in date order
    index.html                self-contained: trend chart and a table linking every night
    nights/DATE/report.json   copies of that night's report (and report.html, when beside it)

Appending a date that is already there replaces that night. Files are written through a
temporary file and ``os.replace``, so a reader never sees half a file.
"""
from __future__ import annotations

import datetime as dt
import html
from pathlib import Path

from pipeline.core import atomic
from pipeline.report.charts import figure_uri, trend_figure
from pipeline.report.page import HTML_NAME
from pipeline.report.summary import denoiser_cells, summary_rows
from schemas.report import EvaluationReport, History, Night, NightSummary

HISTORY_NAME = "history.json"
INDEX_NAME = "index.html"
NIGHTS_DIR = "nights"


def summarize(report: EvaluationReport) -> list[NightSummary]:
    """Per (method, spp), the test summary rows (``summary_rows``)."""
    return [NightSummary(method=r.method, spp=r.spp, relmse=r.relmse, ssim=r.ssim, flip=r.flip,
                         seconds_per_mpx=r.seconds_per_mpx)
            for r in sorted(summary_rows(report.results), key=lambda r: r.spp)]


def load_history(history_dir: str) -> History:
    path = Path(history_dir) / HISTORY_NAME
    return History.model_validate_json(path.read_text()) if path.exists() else History()


def render_index(history: History) -> str:
    """The index page: trend chart, then one row per night (newest first) with its links."""
    rows = []
    for n in reversed(history.nights):
        page = f"<a href='{html.escape(n.report_html)}'>report</a> " if n.report_html else ""
        fails = f"{n.stability_failures} of {n.stability_cells}" if n.stability_cells else "not run"
        best = min(n.summary, key=lambda s: (-s.spp, s.relmse), default=None)
        top = f"{html.escape(best.method)} {best.relmse:.4g} at {best.spp} spp" if best else ""
        rows.append(f"<tr><td>{html.escape(n.date)}</td><td>{page}<a href='{html.escape(n.report_json)}'>json</a></td>"
                    f"<td>{top}</td><td>{fails}</td></tr>")
    chart = f"<img src='{figure_uri(trend_figure(history.nights))}' alt='relMSE per night'>" if history.nights else ""
    return ("<!DOCTYPE html><html><head><meta charset='utf-8'><title>Nightly evaluations</title>"
            "<style>body{font-family:sans-serif;margin:1.5em}table{border-collapse:collapse}"
            "td,th{border:1px solid #bbb;padding:.2em .6em}img{max-width:100%}</style></head><body>"
            f"<h1>Nightly evaluations ({len(history.nights)})</h1>{chart}"
            "<table><tr><th>date</th><th>files</th><th>best at the highest spp</th>"
            "<th>stability failures (denoisers)</th></tr>"
            f"{''.join(rows)}</table></body></html>")


def append_night(history_dir: str, report_json_path: str, date: dt.date | str) -> str:
    """Add (or replace) the night ``date`` with the report at ``report_json_path`` and rewrite the
    index; returns the index page's path."""
    day = date.isoformat() if isinstance(date, dt.date) else dt.date.fromisoformat(date).isoformat()
    root = Path(history_dir)
    night_dir = root / NIGHTS_DIR / day
    night_dir.mkdir(parents=True, exist_ok=True)
    src = Path(report_json_path)
    report = EvaluationReport.model_validate_json(src.read_text())
    atomic.copy_file(src, night_dir / src.name)
    page = None
    if (src.parent / HTML_NAME).exists():
        atomic.copy_file(src.parent / HTML_NAME, night_dir / HTML_NAME)
        page = (night_dir / HTML_NAME).relative_to(root).as_posix()
    night = Night(date=day, report_json=(night_dir / src.name).relative_to(root).as_posix(), report_html=page,
                  summary=summarize(report), stability_failures=sum(r.failed for r in denoiser_cells(report)),
                  stability_cells=len(denoiser_cells(report)))
    history = load_history(history_dir)
    history.nights = sorted([n for n in history.nights if n.date != day] + [night], key=lambda n: n.date)
    atomic.write_text(root / HISTORY_NAME, history.model_dump_json(indent=2))
    index = root / INDEX_NAME
    atomic.write_text(index, render_index(history))
    return str(index)
