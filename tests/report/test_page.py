import base64
import io
import re

import numpy as np
import pytest
from PIL import Image

from pipeline.evaluate.run import evaluate
from pipeline.report.history import append_night, load_history
from pipeline.report.page import write_report
from pipeline.report.summary import headline_markdown
from pipeline.score.aggregate import aggregate
from pipeline.score.floor import noise_floor
from pipeline.score.method import Method
from schemas.report import (
    EvaluationReport,
    ItemInfo,
    MethodInfo,
    MethodTiming,
    MetricSettings,
    ModelSelectionRow,
    StabilityRow,
    StressCaseInfo,
    TimingSettings,
)
from tests.evaluate.conftest import NOISY


def _broken(buffers):
    out = buffers["color"].copy()
    out[:2, :2] = np.nan
    return out


@pytest.fixture
def report_and_strips(items):
    methods = [NOISY, Method("half", lambda b: b["color"] * 0.5), Method("nfor", _broken)]
    per_item, strips = evaluate(items, methods)
    floors = {(False, it.attrs["scene"], it.index): noise_floor(it) for it in items}
    timings = {"half": MethodTiming(median=2.0, q1=1.9, q3=2.2, runs=5), "nfor": MethodTiming(median=9.0, q1=8.0,
                                                                                              q3=9.5, runs=5)}
    rows = aggregate(per_item, {k: f.value for k, f in floors.items()}, timings, noisy="noisy")
    report = EvaluationReport(
        store="s.zarr", model="m.pt", models={"half": "m.pt"}, variant="tiny<1>", host="test cpu",
        items=[ItemInfo(index=i, scene=it.attrs["scene"], split="test", store="s.zarr", reference_spp=f.reference_spp,
                        noise_floor=f.value, floor_source=f.source) for (_, _, i), f, it in zip(floors, floors.values(),
                                                                                            items)],
        selection_items=[5, 6],
        metrics=MetricSettings(trim=0.001, flip_exposures=(-1.0, 3.5, 5), flip_ppd=67.0),
        timing=TimingSettings(width=256, height=256, spp=8, source="test item 0 tiled to 256 x 256", repeats=5,
                              threads=1, host="test cpu"),
        methods=[MethodInfo(name="noisy", family="input", device="cpu"),
                 MethodInfo(name="half", family="model", device="cpu", source="m.pt", params=10, flops_per_mpx=2e9),
                 MethodInfo(name="nfor", family="baseline", device="cpu", same_as=["nfor-twin"])],
        results=rows, per_item=per_item,
        stress_cases=[StressCaseInfo(name="black", description="all-black frame", spp=8),
                      StressCaseInfo(name="1spp", description="one half", spp=1)],
        stability=[StabilityRow(method="noisy", case="black", verdict="ok", relmse=0.0, input_relmse=0.0),
                   StabilityRow(method="half", case="black", verdict="crashed", detail="RuntimeError: <boom>",
                                input_relmse=0.0),
                   StabilityRow(method="nfor", case="black", verdict="degraded", relmse=0.5, input_relmse=0.0,
                                detail="relMSE 0.5 is above the noisy input's 0"),
                   StabilityRow(method="noisy", case="1spp", verdict="ok", relmse=1.0, input_relmse=1.0),
                   StabilityRow(method="half", case="1spp", verdict="ok", relmse=0.3, input_relmse=1.0),
                   StabilityRow(method="nfor", case="1spp", verdict="not applicable", input_relmse=1.0,
                                detail="needs the two half buffers (A and B)")],
        selection_tolerance=0.02,
        model_selection=[ModelSelectionRow(scene="box", model="b1-c8-k3", blocks=1, channels=8, kernel_size=3,
                                           params=10, flops_per_mpx=1e9, val_relmse=0.01, test_relmse=0.02,
                                           chosen=True)],
    )
    return report, strips


def test_write_report_is_self_contained(report_and_strips, tmp_path):
    report, strips = report_and_strips
    html_path, json_path = write_report(report, strips, str(tmp_path / "out"), crop_size=16)
    loaded = EvaluationReport.model_validate_json(open(json_path).read())
    assert loaded.model_dump() == report.model_dump()  # all but the per-tile scores (memory only)
    assert all(r.tiles for r in report.per_item) and not any(r.tiles for r in loaded.per_item)
    page = open(html_path).read()
    assert "tiny&lt;1&gt;" in page and "m.pt" in page and "s.zarr" in page and "test cpu" in page
    assert not re.search(r"(src|href)=['\"](?!data:)", page)  # every asset is inline
    uris = re.findall(r"src='data:image/png;base64,([^']+)'", page)
    assert len(uris) == 3 + 1 + 3 * (3 * 2 + 1)  # speed charts per spp, error vs spp, 3 spp x (crop + map, ref)
    for chart in uris[:4]:
        assert Image.open(io.BytesIO(base64.b64decode(chart))).size[0] > 400
    crop = np.asarray(Image.open(io.BytesIO(base64.b64decode(uris[4 + 4]))))  # first strip: "nfor" (crop, map)
    assert crop.shape == (16, 16, 3)
    heat = np.asarray(Image.open(io.BytesIO(base64.b64decode(uris[4 + 1]))))  # under the "noisy" crop
    assert heat.shape == (16, 16, 3) and heat.std() > 0
    assert "12 values, 1 of 1 items" in page  # non-finite flagged in the table
    assert "RuntimeError: &lt;boom&gt;" in page and "all-black frame" in page and "not applicable" in page
    assert "b1-c8-k3" in page and "chosen" in page and "within 2% of the best" in page
    assert "256 x 256" in page and "1 CPU threads" in page and "validation items 5, 6" in page
    assert "nfor = nfor-twin" in page and "90% interval" in page and "noise floor" in page
    assert "all test scenes" in page and "the item&#x27;s halves at 8 spp" in page


def test_headline_markdown(report_and_strips):
    report, _ = report_and_strips
    md = headline_markdown(report)
    lines = md.splitlines()
    assert lines[0] == "| spp | noisy | half | nfor | best |"  # headline methods and models, in report order
    assert len([line for line in lines if re.match(r"\| \d+ \|", line)]) == 3
    assert "half (" in lines[2] and "(all)" in md
    assert "| s/Mpx | untimed | 2 (IQR 1.9-2.2) | 9 (IQR 8-9.5) | |" in lines
    assert "median of 5 runs after 1 warm-up" in md
    assert "2 of 4 denoiser x case cells failed (1 ok, 1 degraded, 1 not applicable, 1 crashed)" in md
    assert "half on black (crashed), nfor on black (degraded)" in md and "noisy on" not in md
    assert "256 x 256, 1 threads for every method" in md and "box: b1-c8-k3" in md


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
    assert len(s1) == 9 and s2 == pytest.approx({k: v / 2 for k, v in s1.items()})  # the pooled test rows
    assert first.stability_failures == 2 and first.stability_cells == 4
    page = open(index).read()
    assert page.index("2025-01-02") < page.index("2025-01-01")  # newest first
    assert "href='nights/2025-01-01/report.html'" in page and page.count("data:image/png;base64,") == 1
