import numpy as np
import pytest

from pipeline.evaluate.stability import stability_matrix
from pipeline.evaluate.stress import CORRUPTIONS, nearest_spp, stress_cases
from pipeline.score.method import Method, split_halves
from pipeline.store.synthetic import synthetic_item
from tests.evaluate.conftest import NOISY

#: A method that reads the half buffers (like NFOR): their mean.
HALVES_METHOD = Method("halves-mean", lambda b: 0.5 * sum(h["color"] for h in split_halves(b)), halves=True)


@pytest.fixture(scope="module")
def item():
    return synthetic_item(3, height=32, width=32, ladder=[1, 2, 4, 8], split="validation")


@pytest.fixture(scope="module")
def cases(item):
    return {c.name: c for c in stress_cases(item, spp=8, seed=0)}


def test_cases_are_deterministic_and_leave_the_item_alone(item, cases):
    before = item.buffers(8)
    again = {c.name: c for c in stress_cases(item, spp=8, seed=0)}
    other = {c.name: c for c in stress_cases(item, spp=8, seed=1)}
    assert list(cases) == ["1spp", *CORRUPTIONS]
    for name, case in cases.items():
        for k, v in case.inputs(HALVES_METHOD).items():
            np.testing.assert_array_equal(v, again[name].inputs(HALVES_METHOD)[k])
    assert not np.array_equal(cases["fireflies"].inputs(NOISY)["color"], other["fireflies"].inputs(NOISY)["color"])
    for k, v in item.buffers(8).items():
        np.testing.assert_array_equal(v, before[k])
    assert nearest_spp(item, 7) == 8 and nearest_spp(item, 100) == 16 and nearest_spp(item, 3) == 2


def test_each_corruption_does_what_it_says(item, cases):
    clean, ref = item.buffers(8), item.reference
    one = cases["1spp"]
    assert one.spp == 1 and one.item is None
    np.testing.assert_array_equal(one.inputs(NOISY)["color"], item.half("A", 1)["color"])
    with pytest.raises(ValueError, match="half buffers"):
        split_halves(one.inputs(HALVES_METHOD))

    ff = cases["fireflies"]
    a, b = split_halves(ff.inputs(HALVES_METHOD))
    np.testing.assert_array_equal(b["color"], item.half("B", 4)["color"])  # one sample: one half
    np.testing.assert_allclose(ff.inputs(NOISY)["color"], 0.5 * (a["color"] + b["color"]), rtol=1e-6)
    jumps = (ff.inputs(NOISY)["color"] - clean["color"]).max(axis=-1)
    assert 1 <= np.count_nonzero(jumps > 0) <= 0.01 * jumps.size and jumps.max() > 50 * ref.mean()

    nf = cases["nonfinite"].inputs(NOISY)
    assert np.isnan(nf["color"]).any() and np.isinf(nf["color"]).any() and np.isnan(nf["normal"]).any()
    assert np.isfinite(cases["nonfinite"].item.half("B", 4)["color"]).all()

    hdr = cases["extreme_hdr"]
    assert hdr.reference.max() == pytest.approx(1e4 * ref.mean(), rel=1e-5)
    disc = hdr.reference > 1e3 * ref.mean()
    np.testing.assert_allclose(hdr.inputs(NOISY)["color"][disc], hdr.reference[disc])

    blk = cases["black"]
    assert not blk.inputs(NOISY)["color"].any() and not blk.reference.any()
    np.testing.assert_array_equal(blk.inputs(NOISY)["normal"], clean["normal"])

    tex = cases["high_frequency"]
    ratio = tex.reference / np.maximum(ref, 1e-12)
    np.testing.assert_allclose(ratio[0, :4, 0] * ratio[0, 1:5, 0], 0.2, rtol=1e-5)  # alternating 0.2 / 1
    np.testing.assert_allclose(tex.inputs(NOISY)["albedo"], clean["albedo"] * ratio, rtol=1e-5, atol=1e-6)


def test_every_verdict_from_real_inputs(cases):
    def explode(buffers):
        raise RuntimeError("boom")

    def worse(buffers):  # adds noise: never better than its input
        return buffers["color"] + 0.5 * np.abs(buffers["color"]).mean() + 0.05

    methods = [NOISY, Method("explode", explode), Method("flat", lambda b: b["color"][..., 0]),
               Method("clamp", lambda b: np.clip(b["color"], 0, 1)), Method("worse", worse),
               Method("black", lambda b: np.zeros_like(b["color"])), HALVES_METHOD]
    rows = stability_matrix(methods, list(cases.values()), trim=0.0)
    assert len(rows) == len(methods) * len(cases)
    cell = {(r.method, r.case): r for r in rows}
    assert all(cell[("explode", c)].verdict == "crashed" and "boom" in cell[("explode", c)].detail for c in cases)
    assert all(cell[("explode", c)].relmse is None and cell[("explode", c)].failed for c in cases)
    assert cell[("flat", "black")].verdict == "crashed" and "shape" in cell[("flat", "black")].detail
    nan_in = cell[("noisy", "nonfinite")]
    assert nan_in.verdict == "non-finite" and nan_in.nonfinite > 0 and np.isfinite(nan_in.relmse)
    assert cell[("clamp", "nonfinite")].verdict == "non-finite"  # NaN survives a clip
    ok = cell[("clamp", "black")]
    assert ok.verdict == "ok" and not ok.failed and ok.relmse == 0.0 and ok.detail is None
    for c in cases:
        if c != "nonfinite":
            assert cell[("worse", c)].verdict == "degraded" and "above the noisy input" in cell[("worse", c)].detail
        if c != "black":
            assert cell[("black", c)].verdict == "degraded" and "black output" in cell[("black", c)].detail
        assert cell[("noisy", c)].verdict in ("ok", "non-finite")  # the input is never worse than itself
    assert cell[("black", "black")].verdict == "ok"  # a black reference: black is right
    na = cell[("halves-mean", "1spp")]
    assert na.verdict == "not applicable" and not na.failed and "half buffers" in na.detail and na.relmse is None
    assert cell[("halves-mean", "fireflies")].relmse == pytest.approx(cell[("noisy", "fireflies")].relmse, rel=1e-5)
    for r in rows:  # no method that makes its input worse is ok
        assert r.input_relmse == cell[("noisy", r.case)].relmse
        if r.relmse is not None and r.relmse > r.input_relmse * 1.0001 + 1e-6:  # worse by a visible margin
            assert r.verdict != "ok", r


def test_a_stress_error_over_twice_the_methods_own_normal_error_is_degraded(cases):
    blur = Method("blur", lambda b: np.clip(b["color"], 0, None))
    fireflies = cases["fireflies"]
    own = stability_matrix([blur], [fireflies])[0]
    assert own.verdict == "ok" and own.normal_relmse is None  # better than its input, nothing to compare
    normal = {("blur", False, fireflies.spp): own.relmse / 2.5}  # its normal error: 2.5x lower
    (row,) = stability_matrix([blur], [fireflies], normal=normal)
    assert row.verdict == "degraded" and "2.5x its own" in row.detail and row.normal_relmse == own.relmse / 2.5
    (row,) = stability_matrix([blur], [fireflies], normal={("blur", False, fireflies.spp): own.relmse / 1.5})
    assert row.verdict == "ok"  # within twice its normal error
    (row,) = stability_matrix([blur], [fireflies], normal={("blur", True, fireflies.spp): own.relmse / 3})
    assert row.verdict == "ok"  # the held-out items' errors judge only held-out cases
