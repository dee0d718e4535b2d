import time

import numpy as np
import pytest

from pipeline.evaluate.catalog import Entry, select
from pipeline.evaluate.methods import NOISY, Method, time_method
from pipeline.evaluate.metrics import relative_squared_error, relmse
from pipeline.evaluate.run import KernelSplit, evaluate
from pipeline.evaluate.timing import Timer
from schemas.report import MethodInfo


def _box_blur(buffers):
    c = buffers["color"]
    p = np.pad(c, ((1, 1), (1, 1), (0, 0)), mode="edge")
    return sum(p[i : i + c.shape[0], j : j + c.shape[1]] for i in range(3) for j in range(3)) / 9


BLUR = Method("blur", _box_blur)


def test_time_method(items):
    buffers = items[0].buffers(8)
    calls = []
    counting = Method("count", lambda b: calls.append(1) or b["color"] * 2)
    out, spmpx = time_method(counting, buffers, repeats=3)
    assert len(calls) == 4 and spmpx > 0  # one warm-up, three timed
    np.testing.assert_array_equal(out, buffers["color"] * 2)
    out, spmpx = time_method(NOISY, buffers, repeats=3)
    assert out is buffers["color"] and spmpx == 0.0
    with pytest.raises(ValueError):
        time_method(BLUR, buffers, repeats=0)


def test_evaluate_rows_are_item_means(items):
    rows, strips = evaluate(items, [NOISY, BLUR], repeats=1)
    keys = [(r.scene, r.spp, r.method) for r in rows]
    assert keys == [(s, spp, m) for s in ("box", "spheres") for spp in (2, 4, 8) for m in ("noisy", "blur")]
    row = rows[keys.index(("box", 4, "noisy"))]
    expected = np.mean([relmse(it.buffers(4)["color"], it.reference) for it in items[:2]])
    assert row.relmse == pytest.approx(expected) and row.n_items == 2 and row.seconds_per_mpx == 0.0
    noisy = {r.spp: r.relmse for r in rows if r.method == "noisy" and r.scene == "box"}
    assert noisy[2] > noisy[4] > noisy[8]
    assert all(r.nonfinite_items == 0 for r in rows)
    assert [(s.item, s.spp) for s in strips] == [(0, 2), (0, 4), (0, 8)]
    assert list(strips[0].outputs) == ["noisy", "blur"] and strips[0].relmse["blur"] < strips[0].relmse["noisy"]


def test_evaluate_counts_nonfinite_outputs(items):
    def broken(buffers):
        out = buffers["color"].copy()
        out[0, 0] = [np.nan, np.inf, 0.0]
        return out

    rows, strips = evaluate(items[:1], [Method("broken", broken)], spps=[4], repeats=1)
    (row,) = rows
    assert row.nonfinite_values == 2 and row.nonfinite_items == 1 and np.isfinite(row.relmse)
    assert np.isnan(strips[0].outputs["broken"][0, 0, 0])  # strips keep the raw output


def test_evaluate_rejects_training_items_and_bad_outputs(items):
    items[0].attrs["split"] = "train"
    with pytest.raises(ValueError, match="training"):
        evaluate(items, [NOISY], repeats=1)
    with pytest.raises(ValueError, match="shape"):
        evaluate(items[1:], [Method("gray", lambda b: b["depth"])], repeats=1)


def test_evaluate_reports_every_metric_trimmed_and_the_kernel_split(items):
    def split(buffers, reference):  # a "kernel predictor" whose kernels are the 3x3 box
        return KernelSplit(output=_box_blur(buffers), filtered_reference=_box_blur({"color": reference}))

    rows, _ = evaluate(items[:1], [NOISY, BLUR], spps=[4], repeats=1, trim=0.01, splits={"blur": split})
    noisy, blur = rows
    item = items[0]
    x, y = item.buffers(4)["color"], item.reference
    assert noisy.relmse == pytest.approx(relmse(x, y, trim=0.01)) and noisy.relmse != pytest.approx(relmse(x, y))
    assert noisy.flip > blur.flip > 0 and noisy.mse > blur.mse > 0 and noisy.ssim < blur.ssim
    assert noisy.bias_relmse is None and noisy.variance_relmse is None
    bias = _box_blur({"color": y}) - y
    assert blur.bias_relmse == pytest.approx(relative_squared_error(bias, y, 0.01))
    assert blur.variance_relmse == pytest.approx(relative_squared_error(_box_blur(item.buffers(4)) - y - bias, y, 0.01))
    assert 0 < blur.bias_relmse < blur.relmse and 0 < blur.variance_relmse < noisy.relmse


def test_timer_warms_once_per_shape_and_stops_at_its_budget(items):
    calls = []
    counting = Method("count", lambda b: calls.append(1) or b["color"] * 2)
    timer = Timer(repeats=3, budget_s=10.0)
    buffers = items[0].buffers(4)
    out, spmpx = timer.run(counting, buffers)
    assert len(calls) == 4 and spmpx > 0  # one warm-up, three timed
    np.testing.assert_array_equal(out, buffers["color"] * 2)
    timer.run(counting, items[1].buffers(2))
    assert len(calls) == 7  # same shape: no second warm-up
    timer.run(counting, {"color": np.zeros((5, 5, 3), np.float32)})
    assert len(calls) == 11
    slow = Method("slow", lambda b: time.sleep(0.02) or b["color"])
    _, spmpx = Timer(repeats=3, budget_s=0.01).run(slow, buffers)
    assert spmpx == pytest.approx(0.02 / (24 * 24 / 1e6), rel=0.5)  # one timed run, then over budget
    out, spmpx = Timer().run(NOISY, buffers)
    assert out is buffers["color"] and spmpx == 0.0


def test_select_applies_patterns_in_order():
    entries = [Entry(Method(n, lambda b: b["color"]), MethodInfo(name=n, family="baseline", device="cpu"))
               for n in ("noisy", "nfor", "oidn-high-aux", "oidn-fast-aux", "kpcn")]
    names = lambda patterns: [e.method.name for e in select(entries, patterns)]  # noqa: E731
    assert names(["*", "!nfor"]) == ["noisy", "oidn-high-aux", "oidn-fast-aux", "kpcn"]
    assert names(["oidn-*", "!*fast*", "noisy"]) == ["noisy", "oidn-high-aux"]
    assert names(["*", "!nfor", "nfor"]) == [e.method.name for e in entries]
    assert names(["kpcn", "!gaussian"]) == ["kpcn"]  # excluding an absent method is fine
    with pytest.raises(ValueError, match="matches nothing"):
        select(entries, ["bm3d"])
