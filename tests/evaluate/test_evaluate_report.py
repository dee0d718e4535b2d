import base64
import io
import re

import numpy as np
import pytest
from PIL import Image

from pipeline.evaluate.history import append_night, load_history
from pipeline.evaluate.methods import NOISY, Method
from pipeline.evaluate.report import write_report
from pipeline.evaluate.run import evaluate
from pipeline.evaluate.summary import headline_markdown
from schemas.report import (
    EvaluationReport,
    MethodInfo,
    MetricSettings,
    ModelSelectionRow,
    StabilityRow,
    StressCaseInfo,
)


def _broken(buffers):
    out = buffers["color"].copy()
    out[:2, :2] = np.nan
    return out


@pytest.fixture
def report_and_strips(items):
    methods = [NOISY, Method("half", lambda b: b["color"] * 0.5), Method("nfor", _broken)]
    rows, strips = evaluate(items, methods, repeats=1)
    report = EvaluationReport(
        store="s.zarr", model="m.pt", models={"kpcn": "m.pt"}, variant="tiny<1>", items=[0, 1, 2], host="test cpu",
        metrics=MetricSettings(trim=0.001, flip_exposures=(-1.0, 3.5, 5), flip_ppd=67.0),
        methods=[MethodInfo(name="noisy", family="input", device="cpu"),
                 MethodInfo(name="half", family="model", device="cpu", source="m.pt", params=10, flops_per_mpx=2e9),
                 MethodInfo(name="nfor", family="baseline", device="cpu")],
        results=rows,
        stress_cases=[StressCaseInfo(name="black", description="all-black frame", spp=8)],
        stability=[StabilityRow(method="noisy", case="black", relmse=0.0, seconds_per_mpx=0.0),
                   StabilityRow(method="half", case="black", crashed=True, error="RuntimeError: <boom>")],
        selection_tolerance=0.02,
        model_selection=[ModelSelectionRow(scene="box", model="b1-c8-k3", blocks=1, channels=8, kernel_size=3,
                                           params=10, flops_per_mpx=1e9, val_relmse=0.01, chosen=True)],
    )
    return report, strips


def test_write_report_is_self_contained(report_and_strips, tmp_path):
    report, strips = report_and_strips
    html_path, json_path = write_report(report, strips, str(tmp_path / "out"), crop_size=16)
    assert EvaluationReport.model_validate_json(open(json_path).read()) == report
    page = open(html_path).read()
    assert "tiny&lt;1&gt;" in page and "m.pt" in page and "s.zarr" in page and "test cpu" in page
    assert not re.search(r"(src|href)=['\"](?!data:)", page)  # every asset is inline
    uris = re.findall(r"src='data:image/png;base64,([^']+)'", page)
    assert len(uris) == 3 + 1 + 3 * 4  # speed charts per spp, error against spp, 3 spp x (3 methods + reference)
    for chart in uris[:4]:
        assert Image.open(io.BytesIO(base64.b64decode(chart))).size[0] > 400
    crop = np.asarray(Image.open(io.BytesIO(base64.b64decode(uris[4 + 2]))))  # first strip: "nfor"
    assert crop.shape == (16, 16, 3)
    assert page.count("relMSE ") >= 9 and "12 values, 1 of 1 items" in page  # non-finite flagged in the table
    assert "crashed: RuntimeError: &lt;boom&gt;" in page and "all-black frame" in page
    assert "b1-c8-k3" in page and "chosen" in page and "within 2% of the best" in page


def test_headline_markdown(report_and_strips):
    report, _ = report_and_strips
    md = headline_markdown(report)
    lines = md.splitlines()
    assert lines[0] == "| spp | noisy | half | nfor | best |"  # headline methods and models, in report order
    assert len([line for line in lines if re.match(r"\| \d+ \|", line)]) == 3
    assert "half (" in lines[2] and "s/Mpx" in lines[2]
    assert "1 of 2 method x case cells failed (1 crashed, 0 non-finite output): half on black" in md
    assert "box: b1-c8-k3" in md


def test_history_appends_replaces_and_indexes(report_and_strips, tmp_path):
    report, strips = report_and_strips
    _, json_path = write_report(report, strips, str(tmp_path / "night1"))
    hist = tmp_path / "history"
    index = append_night(str(hist), json_path, "2025-01-02")
    append_night(str(hist), json_path, "2025-01-01")
    halved = [r.model_copy(update={"relmse": r.relmse / 2}) for r in report.results]
    better = report.model_copy(update={"results": halved})
    (tmp_path / "night3").mkdir()
    (tmp_path / "night3" / "report.json").write_text(better.model_dump_json())
    assert append_night(str(hist), str(tmp_path / "night3" / "report.json"), "2025-01-02") == index
    history = load_history(str(hist))
    assert [n.date for n in history.nights] == ["2025-01-01", "2025-01-02"]
    first, second = history.nights
    assert second.report_html is None and first.report_html == "nights/2025-01-01/report.html"
    assert (hist / first.report_json).exists() and (hist / first.report_html).exists()
    s1 = {(s.method, s.spp): s.relmse for s in first.summary}
    s2 = {(s.method, s.spp): s.relmse for s in second.summary}
    assert s2 == pytest.approx({k: v / 2 for k, v in s1.items()})
    assert first.stability_failures == 1 and first.stability_cells == 2
    page = open(index).read()
    assert page.index("2025-01-02") < page.index("2025-01-01")  # newest first
    assert "href='nights/2025-01-01/report.html'" in page and page.count("data:image/png;base64,") == 1
