"""NFOR, Gaussian and NL-means as evaluation methods; the half-buffer input convention."""
import numpy as np
import pytest

from pipeline.evaluate.methods import gaussian, nfor_method, nlmeans, noisy
from pipeline.nfor import NforParams
from pipeline.score.method import Method, method_inputs, split_halves
from pipeline.store.item import Item
from tests.nfor.halves import rel_mse, step_edge

NOISY, GAUSSIAN, NLMEANS = noisy("noisy"), gaussian("gaussian"), nlmeans("nlmeans")


def _item() -> Item:
    a, b, truth = step_edge(24, sigma=0.1, seed=9)
    halves = {h: {k: v[None] for k, v in half.items()} for h, half in (("A", a), ("B", b))}
    return Item(0, [4], halves, truth, {"split": "validation"})


def test_only_halves_methods_get_the_half_buffers():
    item = _item()
    plain = method_inputs(NOISY, item, 8)
    assert set(plain) == set(item.buffers(8))
    method = nfor_method(params=NforParams(tile=16))
    both = method_inputs(method, item, 8)
    a, b = split_halves(both)
    assert set(a) == set(b) == set(item.half("A", 4)) and np.array_equal(b["color"], item.half("B", 4)["color"])
    with pytest.raises(ValueError, match="method_inputs"):
        method.fn(plain)
    assert Method("old", lambda buf: buf["color"]).halves is False  # the two-argument form still works


def test_every_baseline_beats_the_noisy_input():
    item = _item()
    nfor = nfor_method(params=NforParams(tile=16))
    errors = {m.name: rel_mse(m.fn(method_inputs(m, item, 8)), item.reference)
              for m in (NOISY, GAUSSIAN, NLMEANS, nfor)}
    assert errors["gaussian"] < errors["noisy"] and errors["nlmeans"] < errors["noisy"]
    assert errors["nfor"] < min(errors["gaussian"], errors["nlmeans"])
    for m in (GAUSSIAN, NLMEANS):
        out = m.fn(item.buffers(8))
        assert out.shape == (24, 24, 3) and out.dtype == np.float32
