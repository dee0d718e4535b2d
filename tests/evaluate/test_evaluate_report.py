import base64
import io
import re

import numpy as np
from PIL import Image

from pipeline.evaluate.methods import NOISY, Method
from pipeline.evaluate.report import write_report
from pipeline.evaluate.run import evaluate
from schemas.report import EvaluationReport


def test_write_report_is_self_contained(items, tmp_path):
    def broken(buffers):
        out = buffers["color"].copy()
        out[:2, :2] = np.nan
        return out

    rows, strips = evaluate(items, [NOISY, Method("half", lambda b: b["color"] * 0.5), Method("nan", broken)], repeats=1)
    report = EvaluationReport(store="s.zarr", model="m.pt", variant="tiny<1>", items=[0, 1, 2], results=rows)
    html_path, json_path = write_report(report, strips, str(tmp_path / "out"))

    assert EvaluationReport.model_validate_json(open(json_path).read()) == report
    page = open(html_path).read()
    assert "tiny&lt;1&gt;" in page and "m.pt" in page and "s.zarr" in page
    assert not re.search(r"(src|href)=['\"](?!data:)", page)  # every asset is inline
    uris = re.findall(r"src='data:image/png;base64,([^']+)'", page)
    assert len(uris) == 1 + 3 * 4  # the plot, then 3 spp x (3 methods + reference)
    plot = Image.open(io.BytesIO(base64.b64decode(uris[0])))
    assert plot.size[0] > 400
    strip = np.asarray(Image.open(io.BytesIO(base64.b64decode(uris[1 + 2]))))  # first strip: "nan"
    assert strip.shape == (24, 24, 3) and strip[0, 0].tolist() == [255, 0, 255]
    assert page.count("relMSE ") >= 9 and "12 values, 1 of 1 items" in page  # non-finite flagged in the table
