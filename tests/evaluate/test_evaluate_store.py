import json

import numpy as np
import pytest

from pipeline.evaluate.methods import NOISY
from pipeline.evaluate.oidn import oidn_methods
from pipeline.evaluate.report import write_report
from pipeline.evaluate.run import evaluate
from pipeline.evaluate.stress import CORRUPTIONS
from pipeline.evaluate.summary import headline_markdown
from pipeline.store import DatasetStore
from schemas.report import EvaluationReport

pytestmark = pytest.mark.pipeline_data


def test_evaluate_noisy_on_tiny_store(tiny_store, tmp_path):
    store = DatasetStore(tiny_store)
    items = [store.read_item(i) for i in store.complete_items(split="validation")]
    assert items and all(it.split == "validation" for it in items)
    rows, strips = evaluate(items, [NOISY], repeats=1)
    assert sum(r.n_items for r in rows) == sum(len(it.total_spps) for it in items)
    for r in rows:
        assert all(np.isfinite([r.relmse, r.mse, r.mape, r.ssim, r.psnr, r.flip])) and r.nonfinite_items == 0
    for scene in {r.scene for r in rows}:
        by_spp = sorted((r.spp, r.relmse) for r in rows if r.scene == scene)
        assert by_spp[-1][1] < by_spp[0][1]  # more samples, closer to the reference
    report = EvaluationReport(store=tiny_store, variant="test", items=[it.index for it in items], results=rows)
    html_path, json_path = write_report(report, strips, str(tmp_path))
    assert EvaluationReport.model_validate_json(open(json_path).read()) == report
    spps = {r.spp for r in rows}
    assert open(html_path).read().count("data:image/png;base64,") == len(spps) + 1 + 2 * len(strips)


def test_evaluate_store_writes_every_section(store_report):
    html_path, json_path = store_report
    report = EvaluationReport.model_validate(json.loads(open(json_path).read()))
    methods = [m.name for m in report.methods]
    assert methods[0] == "noisy" and methods[-1] == "kpcn" and report.models == {"kpcn": report.model}
    assert {m.name for m in oidn_methods()} <= set(methods)
    assert {(r.method, r.spp) for r in report.results} == {(m, s) for m in methods for s in (2, 4, 8, 16)}
    for r in report.results:
        assert all(np.isfinite([r.relmse, r.mse, r.mape, r.ssim, r.psnr, r.flip, r.seconds_per_mpx]))
        assert (r.seconds_per_mpx == 0) == (r.method == "noisy") and r.nonfinite_items == 0
        assert (r.bias_relmse is not None) == (r.method == "kpcn")
    rel = {(r.method, r.spp): r.relmse for r in report.results}
    assert rel[("oidn-high-clean", 2)] < rel[("noisy", 2)] and rel[("kpcn", 2)] < rel[("noisy", 2)]
    info = {m.name: m for m in report.methods}
    assert info["kpcn"].params > 0 and info["kpcn"].flops_per_mpx > 0 and report.host

    cases = [c.name for c in report.stress_cases]
    assert cases == ["1spp", *CORRUPTIONS, "held_out_scene"]
    assert [(r.case, r.method) for r in report.stability] == [(c, m) for c in cases for m in methods]
    cell = {(r.method, r.case): r for r in report.stability}
    assert cell[("noisy", "nonfinite")].nonfinite > 0 and cell[("noisy", "nonfinite")].failed
    assert not cell[("kpcn", "nonfinite")].failed  # the model zeroes non-finite inputs
    assert all(r.crashed == (r.relmse is None) for r in report.stability)

    sel = report.model_selection
    assert {r.model for r in sel} == {"b1-c4-k3", "b1-c8-k3"} and report.selection_tolerance == 0.02
    for scene in {r.scene for r in sel}:
        assert sum(r.chosen for r in sel if r.scene == scene) == 1
    assert next(r for r in sel if r.model == "b1-c4-k3").flops_per_mpx < next(
        r for r in sel if r.model == "b1-c8-k3").flops_per_mpx

    page = open(html_path).read()
    for section in ("Headline", "Accuracy against speed", "Crops", "Stability", "Model size", "held_out_scene"):
        assert section in page
    md = headline_markdown(report)
    assert md.startswith("| spp | noisy |") and "oidn-high-clean" in md and "kpcn" in md
