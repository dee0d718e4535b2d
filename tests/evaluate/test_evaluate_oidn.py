import numpy as np
import pyoidn
import pytest

from pipeline.evaluate.catalog import builtin_entry
from pipeline.evaluate.names import BUILTINS
from pipeline.evaluate.oidn import AUX_MODES, QUALITIES, oidn_denoise, run_filter
from pipeline.score.metrics import relmse
from pipeline.store.synthetic import synthetic_item


@pytest.fixture(scope="module")
def item():
    return synthetic_item(7, height=32, width=40, ladder=[1, 2, 4, 8], split="validation")


def test_every_oidn_variant_denoises_without_touching_its_inputs(item):
    buffers = item.buffers(4)
    before = {k: v.copy() for k, v in buffers.items()}
    methods = [builtin_entry(b, threads=1).method for b in BUILTINS if b.family == "oidn"]
    names = [m.name for m in methods]
    assert names == [f"oidn-{q}-{a}" for q in QUALITIES for a in AUX_MODES] and len(names) == 9
    noisy = relmse(buffers["color"], item.reference)
    for method in methods:
        out = method.fn(buffers)
        assert out.shape == (32, 40, 3) and out.dtype == np.float32 and np.isfinite(out).all()
        assert relmse(out, item.reference) < 0.5 * noisy, method.name
    for k, v in before.items():
        np.testing.assert_array_equal(buffers[k], v)


def test_low_level_filters_match_pyoidn_denoise(item):
    b = item.buffers(4)
    color, albedo, normal = (np.ascontiguousarray(b[k]) for k in ("color", "albedo", "normal"))
    np.testing.assert_array_equal(oidn_denoise(b, "high", "color"), pyoidn.denoise(color, hdr=True, quality="high"))
    np.testing.assert_array_equal(oidn_denoise(b, "fast", "aux"),
                                  pyoidn.denoise(color, albedo, normal, hdr=True, quality="fast"))
    np.testing.assert_array_equal(oidn_denoise(b, "fast", "aux", threads=1), oidn_denoise(b, "fast", "aux"))


def test_prefiltered_auxiliaries_are_smoother_and_change_the_result(item):
    buffers = item.buffers(2)
    clean = run_filter({"albedo": buffers["albedo"]}, "high")
    assert clean.shape == buffers["albedo"].shape and np.isfinite(clean).all()
    # denoised albedo varies less between neighbours than the noisy one
    assert np.abs(np.diff(clean, axis=1)).mean() < np.abs(np.diff(buffers["albedo"], axis=1)).mean()
    aux, cleaned = (oidn_denoise(buffers, "high", a) for a in ("aux", "clean"))
    assert not np.array_equal(aux, cleaned)
    with pytest.raises(ValueError, match="quality"):
        oidn_denoise(buffers, "ultra", "aux")
