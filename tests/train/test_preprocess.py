import numpy as np
import torch

from tests.synthetic import synthetic_item
from pipeline.train.preprocess import (
    FEATURES, IN_CHANNELS, INPUT_BUFFERS, features, fit_standardizer, network_inputs, sanitize, to_tensors,
)


def _tensors(index: int, spp: int = 4) -> dict[str, torch.Tensor]:
    item = synthetic_item(index, height=12, width=14, ladder=[1, 2])
    return to_tensors(item.buffers(spp), INPUT_BUFFERS)


def test_to_tensors_layout():
    item = synthetic_item(0, height=12, width=14, ladder=[1])
    t = to_tensors(item.buffers(2), ["color", "depth"])
    assert t["color"].shape == (1, 3, 12, 14) and t["depth"].shape == (1, 1, 12, 14)
    assert torch.equal(t["color"][0, 2], torch.from_numpy(item.buffers(2)["color"][..., 2]))
    stack = np.stack([item.buffers(2)["color"]] * 5)
    assert to_tensors({"color": stack}, ["color"])["color"].shape == (5, 3, 12, 14)


def test_features_layout_and_depth_scale_invariance():
    b = _tensors(0)
    f = features(b)
    assert f.shape == (1, IN_CHANNELS, 12, 14) and IN_CHANNELS == sum(FEATURES.values()) == 15
    assert torch.allclose(f[:, :3], torch.log1p(b["color"]))
    scaled = features({**b, "depth": b["depth"] * 100.0})
    names = list(FEATURES)
    depth = sum(FEATURES[n] for n in names[:names.index("depth_highpass")])
    assert torch.allclose(scaled[:, depth], f[:, depth], atol=1e-3)


def test_standardizer_matches_numpy():
    batches = [features(_tensors(i)) for i in range(3)] + [features(_tensors(7, spp=2))]
    std = fit_standardizer(lambda: iter(batches))
    stacked = np.concatenate([b.double().numpy() for b in batches]).transpose(1, 0, 2, 3).reshape(IN_CHANNELS, -1)
    expected_std = stacked.std(axis=1)
    expected_std[expected_std < 1e-6] = 1.0
    np.testing.assert_allclose(std.mean.numpy(), stacked.mean(axis=1), rtol=1e-5, atol=1e-7)
    np.testing.assert_allclose(std.std.numpy(), expected_std, rtol=1e-5, atol=1e-7)
    z = torch.cat([std(b) for b in batches]).double()
    varying = torch.from_numpy(stacked.std(axis=1) > 1e-6)
    assert torch.allclose(z.mean(dim=(0, 2, 3)), torch.zeros(IN_CHANNELS, dtype=torch.float64), atol=1e-4)
    spread = z.std(dim=(0, 2, 3), unbiased=False)[varying]
    assert torch.allclose(spread, torch.ones_like(spread), atol=1e-4)


def test_non_finite_values_are_zeroed_and_counted():
    b = _tensors(1)
    b["color"][0, 0, 0, 0] = float("nan")
    b["color"][0, 1, 2, 3] = float("inf")
    b["depth"][0, 0, 5, 5] = float("-inf")
    clean, bad = sanitize(b)
    assert bad == 3 and clean["color"][0, 0, 0, 0] == 0 and clean["depth"][0, 0, 5, 5] == 0
    std = fit_standardizer(lambda: iter([features(clean)]))
    x, color, bad = network_inputs(b, std)
    assert bad == 3 and torch.isfinite(x).all() and torch.isfinite(color).all()
