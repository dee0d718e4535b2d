import numpy as np
import pytest
import torch

from pipeline.store.synthetic import synthetic_item
from pipeline.train.normalize import MIN_STD, Normalizer, moments
from pipeline.train.preprocess import INPUT_BUFFERS, decode_color, encode_color, features, sanitize, to_tensors
from schemas.features import COLOR_FEATURES, feature_layout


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


@pytest.mark.parametrize("kind", list(COLOR_FEATURES))
def test_feature_layouts_and_depth_scale_invariance(kind):
    b = _tensors(0)
    f = features(b, kind)
    layout = feature_layout(kind)
    assert f.shape == (1, sum(layout.values()), 12, 14)
    c = b["color"]
    if kind == "decomposed":
        assert torch.equal(f[:, :3], c.clamp(0, 1)) and torch.allclose(f[:, 3:6], torch.log(c.clamp_min(1)))
        assert torch.all(f[:, 3:6][c <= 1] == 0)
    else:
        assert torch.allclose(f[:, :3], torch.log1p(c) if kind == "log" else c ** (1 / 2.2))
    names = list(layout)
    start = sum(layout[n] for n in names[:names.index("depth_highpass")])
    scaled = features({**b, "depth": b["depth"] * 100.0}, kind)
    assert torch.allclose(scaled[:, start], f[:, start], atol=1e-3)
    assert f[:, -1].max() <= 1.0  # normal variance summed over XYZ: at most 1 for unit normals


@pytest.mark.parametrize("space", ["log", "gamma"])
def test_colour_encoding_round_trips(space):
    c = torch.tensor([0.0, 0.3, 1.0, 7.5, 1200.0])
    torch.testing.assert_close(decode_color(encode_color(c, space), space), c, rtol=1e-5, atol=1e-6)


def _numpy_stats(batches: list[torch.Tensor]) -> np.ndarray:
    return np.concatenate([b.double().numpy() for b in batches]).transpose(1, 0, 2, 3).reshape(batches[0].shape[1], -1)


def test_standardisation_matches_numpy():
    batches = [features(_tensors(i)) for i in range(3)] + [features(_tensors(7, spp=2))]
    norm = Normalizer(batches[0].shape[1])
    norm.fit(lambda: iter(batches), "standardize")
    stacked = _numpy_stats(batches)
    expected_std = stacked.std(axis=1)
    expected_std[expected_std < MIN_STD] = 1.0
    np.testing.assert_allclose(norm.mean.numpy(), stacked.mean(axis=1), rtol=1e-5, atol=1e-7)
    np.testing.assert_allclose(norm.matrix.diagonal().numpy(), 1 / expected_std, rtol=1e-5)
    assert torch.count_nonzero(norm.matrix - torch.diag(norm.matrix.diagonal())) == 0
    z = torch.cat([norm(b) for b in batches]).double()
    varying = torch.from_numpy(stacked.std(axis=1) > MIN_STD)
    assert torch.allclose(z.mean(dim=(0, 2, 3)), torch.zeros(z.shape[1], dtype=torch.float64), atol=1e-4)
    spread = z.std(dim=(0, 2, 3), unbiased=False)[varying]
    assert torch.allclose(spread, torch.ones_like(spread), atol=1e-4)


def test_zca_whitening_decorrelates_and_matches_numpy():
    g = torch.Generator().manual_seed(0)
    mix = torch.randn(5, 5, generator=g)
    batches = [torch.einsum("ij,njhw->nihw", mix, torch.randn(2, 5, 8, 8, generator=g)) + 3.0 for _ in range(4)]
    batches = [torch.cat([b, torch.full((2, 1, 8, 8), 2.0)], dim=1) for b in batches]  # + a constant channel
    mean, cov = moments(lambda: iter(batches))
    stacked = _numpy_stats(batches)
    np.testing.assert_allclose(cov.numpy(), np.cov(stacked, bias=True), rtol=1e-6, atol=1e-9)
    norm = Normalizer(6)
    norm.fit(lambda: iter(batches), "zca")
    assert torch.allclose(norm.matrix, norm.matrix.T, atol=1e-6)
    white = _numpy_stats([norm(b) for b in batches])
    np.testing.assert_allclose(np.cov(white[:5], bias=True), np.eye(5), atol=2e-3)
    np.testing.assert_allclose(white[5], 0.0, atol=1e-6)  # the constant channel is only centred
    lam, u = np.linalg.eigh(np.cov(stacked[:5], bias=True))
    zca = u @ np.diag(1 / np.sqrt(lam + 1e-4 * np.mean(np.r_[lam, 1.0]))) @ u.T
    np.testing.assert_allclose(norm.matrix[:5, :5].numpy(), zca, rtol=1e-3, atol=1e-4)


def test_non_finite_values_are_zeroed_and_counted():
    b = synthetic_item(1, height=12, width=14, ladder=[1, 2]).buffers(4)
    b["color"][0, 0, 0] = np.nan
    b["color"][2, 3, 1] = np.inf
    b["depth"][5, 5, 0] = -np.inf
    before = b["albedo"].copy()
    clean, bad = sanitize(b)
    assert bad == 3 and clean["color"][0, 0, 0] == 0 and clean["depth"][5, 5, 0] == 0
    assert np.isnan(b["color"][0, 0, 0]) and np.array_equal(clean["albedo"], before)  # inputs untouched
    assert torch.isfinite(features(to_tensors(clean, INPUT_BUFFERS))).all()
