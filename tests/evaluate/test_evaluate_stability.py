import numpy as np
import pytest

from pipeline.evaluate.methods import NOISY, Method, split_halves
from pipeline.evaluate.stability import stability_matrix
from pipeline.evaluate.stress import CORRUPTIONS, nearest_spp, stress_cases
from tests.synthetic import synthetic_item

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


def test_failing_methods_are_recorded_never_dropped(cases):
    def explode(buffers):
        raise RuntimeError("boom")

    methods = [NOISY, Method("explode", explode), Method("flat", lambda b: b["color"][..., 0]),
               Method("clamp", lambda b: np.clip(b["color"], 0, 1)), HALVES_METHOD]
    rows = stability_matrix(methods, list(cases.values()), repeats=1, trim=0.0)
    assert len(rows) == len(methods) * len(cases)
    cell = {(r.method, r.case): r for r in rows}
    assert all(cell[("explode", c)].crashed and "boom" in cell[("explode", c)].error for c in cases)
    assert all(cell[("explode", c)].relmse is None and cell[("explode", c)].failed for c in cases)
    assert cell[("flat", "black")].crashed and "shape" in cell[("flat", "black")].error
    nan_in = cell[("noisy", "nonfinite")]
    assert not nan_in.crashed and nan_in.nonfinite > 0 and nan_in.failed and np.isfinite(nan_in.relmse)
    assert cell[("clamp", "nonfinite")].nonfinite > 0  # NaN survives a clip
    ok = cell[("clamp", "black")]
    assert not ok.failed and ok.relmse == 0.0 and ok.seconds_per_mpx > 0
    assert cell[("noisy", "extreme_hdr")].relmse > 0
    assert cell[("halves-mean", "1spp")].crashed and "half buffers" in cell[("halves-mean", "1spp")].error
    assert cell[("halves-mean", "fireflies")].relmse == pytest.approx(cell[("noisy", "fireflies")].relmse, rel=1e-5)
