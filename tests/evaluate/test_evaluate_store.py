import json

import numpy as np
import pytest

from pipeline.evaluate.run import evaluate
from pipeline.evaluate.stress import CORRUPTIONS
from pipeline.report.summary import headline_markdown
from pipeline.score.aggregate import aggregate
from pipeline.score.floor import noise_floor
from pipeline.store import DatasetStore
from schemas.report import EvaluationReport
from tests.evaluate.conftest import NOISY

pytestmark = pytest.mark.pipeline_data


def test_evaluate_noisy_on_tiny_store(tiny_store):
    store = DatasetStore(tiny_store)
    items = [store.read_item(i) for i in store.complete_items(split="test")]
    assert items and all(it.split == "test" for it in items)
    per_item, _ = evaluate(items, [NOISY])
    rows = aggregate(per_item, {(False, it.attrs["scene"], it.index): noise_floor(it).value for it in items}, {})
    assert sum(r.n_items for r in rows) == sum(len(it.total_spps) for it in items)
    for r in rows:
        assert all(np.isfinite([r.relmse, r.mse, r.mape, r.ssim, r.psnr, r.flip])) and r.nonfinite_items == 0
        assert 0 < r.noise_floor < r.relmse  # the 256-spp reference is cleaner than any rung
    by_spp = sorted((r.spp, r.relmse, r.noise_floor) for r in rows)
    assert by_spp[-1][1] < by_spp[0][1]  # more samples, closer to the reference
    # the floor scales the top rung's own error (16 spp) to the reference's 256 spp
    assert by_spp[-1][2] == pytest.approx(by_spp[-1][1] * 16 / 256, rel=0.5)


def test_evaluate_store_writes_every_section(store_report):
    html_path, json_path = store_report
    report = EvaluationReport.model_validate(json.loads(open(json_path).read()))
    methods = [m.name for m in report.methods]
    assert methods[0] == "noisy" and methods[-1] == "kpcn" and report.models == {"kpcn": report.model}
    assert "nfor" in methods and any(m.startswith("oidn-") for m in methods)
    test = [i for i in report.items if not i.held_out]
    held = [i for i in report.items if i.held_out]
    assert {i.split for i in test} == {"test"} and len(held) == 1 and held[0].scene != test[0].scene
    assert all(i.noise_floor > 0 and i.reference_spp == 256 for i in report.items)
    assert report.selection_items and not set(report.selection_items) & {i.index for i in test}
    scenes = {(r.scene, r.held_out) for r in report.results}
    assert scenes == {(test[0].scene, False), (held[0].scene, True)}
    assert {(r.method, r.spp) for r in report.results} == {(m, s) for m in methods for s in (2, 4, 8, 16)}
    for r in report.results:
        assert all(np.isfinite([r.relmse, r.mse, r.mape, r.ssim, r.psnr, r.flip, r.seconds_per_mpx]))
        assert (r.seconds_per_mpx == 0) == (r.method == "noisy") and r.nonfinite_items == 0
        assert (r.bias_relmse is not None) == (r.method == "kpcn") and r.noise_floor > 0
    assert len(report.per_item) == len(report.items) * 4 * len(methods)
    rel = {(r.method, r.spp): r.relmse for r in report.results if not r.held_out}
    assert rel[("oidn-high-clean", 2)] < rel[("noisy", 2)] and rel[("kpcn", 2)] < rel[("noisy", 2)]
    info = {m.name: m for m in report.methods}
    assert info["kpcn"].params > 0 and info["kpcn"].flops_per_mpx > 0 and report.host
    assert report.timing.width == report.timing.height == 64 and report.timing.threads == 1

    # the JSON carries the floor and the interval columns
    raw = json.loads(open(json_path).read())
    assert {"noise_floor", "relmse_ci90", "relmse_min", "relmse_max", "relmse_corrected", "at_floor", "paired",
            "worse_than_noisy", "seconds_iqr"} <= set(raw["results"][0])
    assert "tiles" not in raw["per_item"][0]  # the paired comparison's units stay in memory
    for r in report.results:  # every method against the cell's best stock OIDN mode
        assert r.paired is not None and r.paired.reference.startswith("oidn-")
        low, high = r.paired.diff_ci95
        assert low <= r.paired.diff <= high and (r.paired.call == "at floor") == (r.at_floor and r.paired.call !=
                                                                                  "reference")
        if r.paired.call in ("win", "loss", "tie"):
            assert (r.paired.call == "win") == (high < 0) and (r.paired.call == "loss") == (low > 0)
        assert r.relmse_corrected < r.relmse  # the 256-spp reference's own error taken out
    assert all(t.runs == 5 and t.q1 <= t.median <= t.q3 for n, t in report.timings.items() if n != "noisy")
    assert {"noise_floor", "floor_source", "split", "scene"} <= set(raw["items"][0])

    cases = [c.name for c in report.stress_cases]
    assert cases == ["1spp", *CORRUPTIONS, "held_out_scene"]
    assert [(r.case, r.method) for r in report.stability] == [(c, m) for c in cases for m in methods]
    cell = {(r.method, r.case): r for r in report.stability}
    assert cell[("noisy", "nonfinite")].verdict == "non-finite"
    assert cell[("kpcn", "nonfinite")].verdict != "non-finite"  # the model zeroes non-finite inputs
    assert cell[("nfor", "1spp")].verdict == "not applicable" and "half buffers" in cell[("nfor", "1spp")].detail
    for r in report.stability:  # no method that makes an image worse than its input is ok
        assert (r.relmse is None) == (r.verdict in ("not applicable", "crashed"))
        if r.relmse is not None and r.relmse > r.input_relmse * 1.0001 + 1e-6:  # worse by a visible margin
            assert r.verdict != "ok", r
    oidn = [m for m in methods if m.startswith("oidn-")]
    assert all(cell[(m, "extreme_hdr")].verdict == "degraded" for m in oidn)  # blown-up highlights
    assert all(cell[(m, "nonfinite")].verdict == "degraded" and "black" in cell[(m, "nonfinite")].detail
               for m in oidn)  # OIDN answers NaN input with a black frame

    sel = report.model_selection
    assert {r.model for r in sel} == {"b1-c4-k3", "b1-c8-k3"} and report.selection_tolerance == 0.02
    assert all(r.test_relmse is not None for r in sel)
    for scene in {r.scene for r in sel}:
        assert sum(r.chosen for r in sel if r.scene == scene) == 1
    assert next(r for r in sel if r.model == "b1-c4-k3").flops_per_mpx < next(
        r for r in sel if r.model == "b1-c8-k3").flops_per_mpx

    page = open(html_path).read()
    for section in ("Items", "Headline", "Accuracy against speed", "Per item", "Crops", "Stability", "Model per scene",
                    "Model size", "held_out_scene", "(held out)", "error map"):
        assert section in page
    md = headline_markdown(report)
    assert md.startswith("| spp | noisy |") and "kpcn" in md


def test_identical_modes_are_one_row(store_report):
    report = EvaluationReport.model_validate_json(open(store_report[1]).read())
    merged = [m for m in report.methods if m.same_as]
    names = [m.name for m in report.methods]
    for m in merged:
        assert not set(m.same_as) & set(names)  # a merged mode has no row of its own
    rows = {r.method for r in report.results} | {r.method for r in report.stability}
    assert rows == set(names)
