import time

import numpy as np
import pytest

from pipeline.evaluate.catalog import Entry, available, select
from pipeline.evaluate.identical import IdenticalOutputs
from pipeline.evaluate.names import BUILTIN_METHODS, registered_names, select_names
from pipeline.evaluate.run import evaluate
from pipeline.evaluate.timing import tiled_item, time_method
from pipeline.score.aggregate import aggregate, interval
from pipeline.score.floor import noise_floor
from pipeline.score.method import KernelSplit, Method
from pipeline.score.metrics import relative_squared_error, relmse
from schemas.report import ALL_SCENES, MethodInfo, MethodTiming
from tests.evaluate.conftest import NOISY, synthetic_item


def _box_blur(buffers):
    c = buffers["color"]
    p = np.pad(c, ((1, 1), (1, 1), (0, 0)), mode="edge")
    return sum(p[i : i + c.shape[0], j : j + c.shape[1]] for i in range(3) for j in range(3)) / 9


BLUR = Method("blur", _box_blur)


def _floors(items, held_out=()):
    return {**{(False, it.attrs["scene"], it.index): noise_floor(it).value for it in items},
            **{(True, it.attrs["scene"], it.index): noise_floor(it).value for it in held_out}}


def test_rows_are_item_means_with_spread_per_scene_and_over_all_scenes(items):
    per_item, strips = evaluate(items, [NOISY, BLUR])
    assert len(per_item) == 3 * 3 * 2 and {r.item for r in per_item} == {0, 1, 2}
    rows = aggregate(per_item, _floors(items), {"blur": MethodTiming(median=0.5, q1=0.4, q3=0.6, runs=5)})
    keys = [(r.scene, r.spp, r.method) for r in rows]
    assert keys == [(s, spp, m) for s in ("box", "spheres", ALL_SCENES) for spp in (2, 4, 8) for m in ("noisy", "blur")]
    row = rows[keys.index(("box", 4, "noisy"))]
    per = [relmse(it.buffers(4)["color"], it.reference) for it in items[:2]]
    assert row.relmse == pytest.approx(np.mean(per)) and row.n_items == 2 and row.seconds_per_mpx == 0.0
    assert (row.relmse_min, row.relmse_max) == pytest.approx((min(per), max(per)))
    low, high = row.relmse_ci90
    assert min(per) <= low <= row.relmse <= high <= max(per)
    pooled = rows[keys.index((ALL_SCENES, 4, "noisy"))]
    every = [relmse(it.buffers(4)["color"], it.reference) for it in items]
    assert pooled.n_items == 3 and pooled.relmse == pytest.approx(np.mean(every))
    assert rows[keys.index(("spheres", 4, "noisy"))].relmse_ci90 is None  # one item: no interval
    assert rows[keys.index(("box", 4, "blur"))].seconds_per_mpx == 0.5
    assert rows[keys.index(("box", 4, "blur"))].seconds_iqr == (0.4, 0.6) and row.seconds_iqr is None
    noisy = {r.spp: r.relmse for r in rows if r.method == "noisy" and r.scene == "box"}
    assert noisy[2] > noisy[4] > noisy[8]
    assert all(r.nonfinite_items == 0 for r in rows)
    assert [(s.item, s.spp) for s in strips] == [(0, 2), (0, 4), (0, 8)]
    assert list(strips[0].outputs) == ["noisy", "blur"]
    first = {r.method: r.relmse for r in per_item if r.item == 0 and r.spp == 2}
    assert relmse(strips[0].outputs["blur"], items[0].reference) == first["blur"] < first["noisy"]


def test_cells_call_wins_ties_floors_and_failures(items):
    oidn = Method("oidn-high-clean", _box_blur)
    worse = Method("bad", lambda b: b["color"] * 3.0)  # worse than the input: a failure
    per_item, _ = evaluate(items[:2], [NOISY, oidn, worse], spps=[8])
    floors = {(False, "box", it.index): 1e-5 for it in items[:2]}
    rows = {r.method: r for r in aggregate(per_item, floors, {}, noisy="noisy", references=["oidn-high-clean"])}
    assert rows["oidn-high-clean"].paired.call == "reference" and not any(r.at_floor for r in rows.values())
    assert rows["noisy"].paired.call == "loss" and rows["noisy"].paired.ratio > 1
    assert rows["bad"].worse_than_noisy and rows["bad"].paired.call == "loss"
    assert not rows["noisy"].worse_than_noisy and not rows["oidn-high-clean"].worse_than_noisy
    assert rows["noisy"].relmse_corrected < rows["noisy"].relmse  # the synthetic 1024-spp reference's floor
    noisy_floor = {k: 10 * rows["noisy"].relmse for k in floors}  # a reference noisier than every method
    judged = {r.method: r for r in aggregate(per_item, noisy_floor, {}, noisy="noisy",
                                             references=["oidn-high-clean"])}
    assert all(r.at_floor for r in judged.values())
    assert judged["noisy"].paired.call == "at floor" and judged["bad"].worse_than_noisy  # failures still flagged


def test_held_out_rows_come_after_the_test_rows_and_stay_out_of_all(items):
    held = [synthetic_item(7, "attic", [1, 2, 4], seed=3)]
    per_item, strips = evaluate(items[:1], [NOISY], spps=[4], held_out=held)
    rows = aggregate(per_item, _floors(items[:1], held), {})
    assert [(r.scene, r.held_out) for r in rows] == [("box", False), ("attic", True)]
    assert [(s.item, s.held_out) for s in strips] == [(0, False), (7, True)]


def test_evaluate_counts_nonfinite_outputs(items):
    def broken(buffers):
        out = buffers["color"].copy()
        out[0, 0] = [np.nan, np.inf, 0.0]
        return out

    per_item, strips = evaluate(items[:1], [Method("broken", broken)], spps=[4])
    (row,) = aggregate(per_item, _floors(items[:1]), {})
    assert row.nonfinite_values == 2 and row.nonfinite_items == 1 and np.isfinite(row.relmse)
    assert np.isnan(strips[0].outputs["broken"][0, 0, 0])  # strips keep the raw output


def test_evaluate_rejects_training_items_and_bad_outputs(items):
    items[0].attrs["split"] = "train"
    with pytest.raises(ValueError, match="training"):
        evaluate(items, [NOISY])
    with pytest.raises(ValueError, match="shape"):
        evaluate(items[1:], [Method("gray", lambda b: b["depth"])])


def test_evaluate_reports_every_metric_trimmed_and_the_kernel_split(items):
    def split(buffers, reference):  # a "kernel predictor" whose kernels are the 3x3 box
        return KernelSplit(output=_box_blur(buffers), filtered_reference=_box_blur({"color": reference}))

    kernels = Method("blur", _box_blur, split=split)
    per_item, _ = evaluate(items[:1], [NOISY, kernels], spps=[4], trim=0.01)
    noisy, blur = aggregate(per_item, _floors(items[:1]), {})
    item = items[0]
    x, y = item.buffers(4)["color"], item.reference
    assert noisy.relmse == pytest.approx(relmse(x, y, trim=0.01)) and noisy.relmse != pytest.approx(relmse(x, y))
    assert noisy.flip > blur.flip > 0 and noisy.mse > blur.mse > 0 and noisy.ssim < blur.ssim
    assert noisy.bias_relmse is None and noisy.variance_relmse is None
    bias = _box_blur({"color": y}) - y
    assert blur.bias_relmse == pytest.approx(relative_squared_error(bias, y, 0.01))
    assert blur.variance_relmse == pytest.approx(relative_squared_error(_box_blur(item.buffers(4)) - y - bias, y, 0.01))
    assert 0 < blur.bias_relmse < blur.relmse and 0 < blur.variance_relmse < noisy.relmse


def test_identical_modes_are_found_across_every_input(items):
    twin = Method("blur-twin", lambda b: _box_blur(b).copy())
    close = Method("blur-close", lambda b: _box_blur(b) + 1e-3 * (b["color"] > 1.0))
    identical = IdenticalOutputs(["noisy", "blur", "blur-twin", "blur-close"])
    evaluate(items, [NOISY, BLUR, twin, close], identical=identical)
    assert identical.groups() == {"noisy": [], "blur": ["blur-twin"], "blur-close": []}
    identical.observe({"blur": np.zeros((2, 2, 3)), "blur-close": np.zeros((2, 2, 3))})  # twin did not run
    assert identical.groups() == {"noisy": [], "blur": [], "blur-twin": [], "blur-close": []}


def test_noise_floor_estimates_the_references_error(items):
    item = synthetic_item(5, "box", [1, 4, 16, 64], size=32)
    top = 2 * item.ladder[-1]
    item.attrs["reference"] = {"kind": "path_traced", "spp": top}  # a reference as noisy as the top rung
    true = relmse(item.buffers(top)["color"], item.reference)
    floor = noise_floor(item)
    assert floor.value == pytest.approx(true, rel=0.3) and floor.reference_spp == top and "halves" in floor.source
    item.attrs["reference"] = {"kind": "path_traced", "spp": 8 * top}
    assert noise_floor(item).value == pytest.approx(floor.value / 8)
    item.attrs["reference"] = {"kind": "path_traced", "spp": 4096, "rel_mse_estimate": 2e-4}
    assert noise_floor(item).value == pytest.approx(floor.value * top / 4096) and "own estimate: 0.0002" in \
        noise_floor(item).source
    item.attrs["reference"] = {"kind": "nfor", "spp": 64}
    with pytest.raises(ValueError, match="path-traced"):
        noise_floor(item)


def test_interval_is_seeded_and_degenerate_cases_are_plain():
    values = [0.1, 0.2, 0.4, 0.3]
    assert interval(values) == interval(values) and interval([0.5]) is None and interval([0.2, 0.2]) == (0.2, 0.2)
    low, high = interval(values)
    assert 0.1 <= low < np.mean(values) < high <= 0.4


def test_time_method_and_the_tiled_input(items):
    big = tiled_item(items[0], 50)
    assert big.reference.shape == (50, 50, 3) and big.halves["A"]["color"].shape == (3, 50, 50, 3)
    np.testing.assert_array_equal(big.reference[24:48, 24:48], items[0].reference)
    buffers = big.buffers(4)
    calls = []
    counting = Method("count", lambda b: calls.append(1) or b["color"] * 2)
    timing = time_method(counting, buffers, repeats=5)
    assert timing.runs == 5 and len(calls) == 6 and 0 < timing.q1 <= timing.median <= timing.q3  # 1 warm-up
    slow = Method("slow", lambda b: time.sleep(0.02) or b["color"])
    assert time_method(slow, buffers).median == pytest.approx(0.02 / (50 * 50 / 1e6), rel=0.5)
    assert time_method(NOISY, buffers).median == 0.0 and time_method(NOISY, buffers).runs == 0
    with pytest.raises(ValueError, match="repeats >= 5"):
        time_method(BLUR, buffers, repeats=3)


def test_select_applies_patterns_in_order_and_names_the_known_methods():
    entries = [Entry(Method(n, lambda b: b["color"]), MethodInfo(name=n, family="baseline", device="cpu"))
               for n in ("noisy", "nfor", "oidn-high-aux", "oidn-fast-aux", "kpcn")]
    names = lambda patterns: [e.method.name for e in select(entries, patterns)]  # noqa: E731
    assert names(["*", "!nfor"]) == ["noisy", "oidn-high-aux", "oidn-fast-aux", "kpcn"]
    assert names(["oidn-*", "!*fast*", "noisy"]) == ["noisy", "oidn-high-aux"]
    assert names(["*", "!nfor", "nfor"]) == [e.method.name for e in entries]
    assert names(["kpcn", "!gaussian"]) == ["kpcn"]  # excluding an absent method is fine
    with pytest.raises(ValueError, match=r"'bm3d' matches no method; known methods: noisy, nfor, oidn-high-aux"):
        select(entries, ["bm3d"])
    assert [e.method.name for e in available([])] == list(BUILTIN_METHODS)  # the light list is the registry
    known = registered_names(["kpcn"])
    assert known[0] == "noisy" and {"gaussian", "nlmeans", "nfor", "oidn-high-clean"} <= set(known)
    assert known[-1] == "kpcn" and select_names(known, ["oidn-high-*"]) == [f"oidn-high-{a}" for a in
                                                                          ("color", "aux", "clean")]
