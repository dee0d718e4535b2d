"""Every failure is flagged: on the real tiny store, a planted method worse than the noisy input
and one that breaks on a stress case (fine on normal items) are named in the report's JSON, its
HTML and the results page written from the kept JSON."""
import json

import numpy as np
import pytest

from pipeline.evaluate import stage
from pipeline.evaluate.catalog import Entry
from pipeline.report.keep import keep_result
from pipeline.report.results_page import results_markdown
from pipeline.report.summary import WORSE_MARK
from pipeline.score.method import Method
from schemas.report import EvaluationReport, MethodInfo
from schemas.run import EvaluationConfig

pytestmark = pytest.mark.pipeline_data


def _brighten(buffers):  # four times too bright: worse than its input everywhere
    return buffers["color"] * 4.0 + 0.5


def _box(buffers):  # a 3x3 box filter: it smears a firefly over its neighbours instead of removing it
    c = buffers["color"]
    p = np.pad(c, ((1, 1), (1, 1), (0, 0)), mode="edge")
    return sum(p[i: i + c.shape[0], j: j + c.shape[1]] for i in range(3) for j in range(3)) / 9


PLANTED = [Entry(Method("brighten", _brighten), MethodInfo(name="brighten", family="baseline", device="cpu")),
           Entry(Method("box", _box), MethodInfo(name="box", family="baseline", device="cpu"))]


@pytest.fixture(scope="module")
def planted_report(tiny_store, tmp_path_factory) -> tuple[str, str]:
    real = stage.available
    cfg = EvaluationConfig(methods=["noisy", "oidn-high-clean", "brighten", "box"], timing_size=32,
                           held_out_spaces=[])
    with pytest.MonkeyPatch.context() as mp:
        mp.setattr(stage, "available", lambda *a, **k: real(*a, **k) + PLANTED)
        return stage.evaluate_store(tiny_store, None, cfg, str(tmp_path_factory.mktemp("planted")))


def test_both_failures_are_flagged_in_json_html_and_the_results_page(planted_report, tmp_path):
    html_path, json_path = planted_report
    report = EvaluationReport.model_validate_json(open(json_path).read())
    rows = {(r.method, r.spp): r for r in report.results}
    assert all(rows[("brighten", s)].worse_than_noisy for s in (2, 4, 8, 16))
    assert not any(rows[(m, s)].worse_than_noisy for m in ("noisy", "oidn-high-clean") for s in (2, 4, 8, 16))
    cell = {(r.method, r.case): r for r in report.stability}
    firefly = cell[("box", "fireflies")]
    assert firefly.relmse < firefly.input_relmse  # better than its input: the old rule called this ok
    assert firefly.verdict == "degraded" and "its own" in firefly.detail
    assert firefly.relmse > 2 * firefly.normal_relmse
    raw = json.loads(open(json_path).read())
    assert any(f.startswith("brighten is worse than the noisy input") for f in raw["failures"])
    assert any(f.startswith("box on the stress case fireflies: degraded") for f in raw["failures"])
    assert {"worse_than_noisy", "at_floor", "paired", "relmse_corrected", "seconds_iqr"} <= set(raw["results"][0])

    page = open(html_path).read()
    assert "brighten is worse than the noisy input" in page and "box on the stress case fireflies: degraded" in page
    assert f"{WORSE_MARK} worse than noisy" in page  # the cells are marked

    keep_result("quickstart", json_path, tmp_path)
    md = results_markdown(tmp_path)
    assert "- brighten is worse than the noisy input" in md and "- box on the stress case fireflies: degraded" in md
    assert "FAILED" in md and "/tmp" not in md
