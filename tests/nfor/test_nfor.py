"""NFOR end to end: known answers, symmetry, degenerate inputs, tiles, devices, real renders."""
import numpy as np
import pytest
import torch

from pipeline.nfor import NforParams, nfor
from tests.nfor.halves import halves_from, rel_mse, step_edge

PARAMS = NforParams(tile=16)


def test_step_edge_noise_removed_edge_kept():
    a, b, truth = step_edge(32, sigma=0.1)
    out = nfor(a, b, PARAMS, device="cpu")
    noisy = 0.5 * (a["color"] + b["color"])
    assert rel_mse(out.color, truth) < 0.05 * rel_mse(noisy, truth)
    assert float(out.color[:, 16].mean() - out.color[:, 15].mean()) > 0.55  # the 0.6 step stays sharp
    assert np.abs(out.color - truth).max() < 0.1
    assert out.color.shape == out.color_a.shape == out.color_b.shape == (32, 32, 3)
    assert out.color.dtype == np.float32
    assert out.stats["solver"]["windows"] == 5 * 32 * 32 and out.stats["solver"]["fallbacks"] == 0


def test_swapping_the_halves_changes_nothing_but_their_order():
    a, b, _ = step_edge(24, sigma=0.15, seed=4)
    ab, ba = nfor(a, b, PARAMS, device="cpu"), nfor(b, a, PARAMS, device="cpu")
    np.testing.assert_allclose(ab.color, ba.color, rtol=1e-5, atol=1e-6)
    np.testing.assert_allclose(ab.color_a, ba.color_b, rtol=1e-5, atol=1e-6)


@pytest.mark.parametrize("case", ["constant", "black", "flat_features", "zero_variance", "huge_range"])
def test_degenerate_inputs_give_finite_output(case):
    size = 20
    albedo = np.full((size, size, 3), 0.5)
    truth = np.full((size, size, 3), 0.3)
    sigma = 0.05
    if case == "black":
        truth, albedo = np.zeros_like(truth), np.zeros_like(albedo)
    if case in ("constant", "black", "zero_variance"):
        sigma = 0.0
    a, b = halves_from(truth, albedo, sigma, depth=np.zeros((size, size, 1)) if case == "black" else None)
    if case == "huge_range":
        a["color"][3, 4] = b["color"][7, 7] = 1e5  # fireflies
        a["color_var"][3, 4] = b["color_var"][7, 7] = 1e9
    out = nfor(a, b, PARAMS, device="cpu")
    for img in (out.color, out.color_a, out.color_b):
        assert np.isfinite(img).all()
    if case in ("constant", "black", "zero_variance"):
        np.testing.assert_allclose(out.color, truth, atol=1e-5)


def test_tile_size_does_not_change_the_result():
    a, b, _ = step_edge(27, sigma=0.1, seed=7)
    small, large = nfor(a, b, NforParams(tile=8), device="cpu"), nfor(a, b, NforParams(tile=64), device="cpu")
    np.testing.assert_allclose(small.color, large.color, rtol=1e-4, atol=1e-5)


@pytest.mark.skipif(not torch.cuda.is_available(), reason="needs a CUDA device")
def test_cuda_agrees_with_cpu():
    a, b, _ = step_edge(40, sigma=0.1, seed=8)
    cpu, cuda = nfor(a, b, PARAMS, device="cpu"), nfor(a, b, PARAMS, device="cuda")
    assert cuda.stats["device"].startswith("cuda")
    np.testing.assert_allclose(cuda.color, cpu.color, rtol=1e-3, atol=1e-4)
    np.testing.assert_allclose(cuda.color_a, cpu.color_a, rtol=1e-3, atol=1e-4)


@pytest.mark.pipeline_data
def test_nfor_on_a_real_rendered_item(tiny_store):
    from pipeline.store import DatasetStore

    store = DatasetStore(tiny_store)
    errors = []  # (nfor, noisy) relMSE per held-out item
    for index in store.complete_items("validation") + store.complete_items("test"):
        item = store.read_item(index)
        low = item.ladder[0]  # 32x32 px: at higher spp the 256-spp reference's own noise dominates
        out = nfor(item.half("A", low), item.half("B", low), device="cpu")
        assert np.isfinite(out.color).all() and out.stats["solver"]["fallbacks"] == 0
        errors.append((rel_mse(out.color, item.reference), rel_mse(item.buffers(2 * low)["color"], item.reference)))
    assert all(ours < 0.7 * noisy for ours, noisy in errors), errors  # each item clearly better
    assert np.mean([e[0] for e in errors]) < 0.5 * np.mean([e[1] for e in errors]), errors  # halved on average


def test_non_finite_inputs_are_zeroed_counted_and_give_finite_output():
    a, b, truth = step_edge(24, sigma=0.1, seed=2)
    a, b = ({k: np.array(v, dtype=np.float32) for k, v in h.items()} for h in (a, b))  # own, writable
    a["color"][2, 3] = np.nan
    b["color_var"][5, 5] = np.inf
    a["depth"][7, 7] = -np.inf
    b["normal"][1, 1] = np.nan
    out = nfor(a, b, PARAMS, device="cpu")
    assert out.stats["nonfinite_inputs"] == 3 + 3 + 1 + 3  # every channel of each bad pixel
    assert np.isfinite(out.color).all() and np.isfinite(out.color_a).all()
    noisy = 0.5 * (a["color"] + b["color"])
    assert rel_mse(out.color, truth) < rel_mse(np.nan_to_num(noisy), truth)
