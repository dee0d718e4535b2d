import numpy as np
import pytest

from pipeline.patches.importance import importance_map, window_means
from pipeline.patches.sampling import DartStats, dart_throw, uniform_origins
from pipeline.store.synthetic import synthetic_item


def test_window_means_equal_brute_force():
    values = np.random.default_rng(0).random((9, 12))
    means = window_means(values, 4)
    assert means.shape == (6, 9)
    brute = np.array([[values[y:y + 4, x:x + 4].mean() for x in range(9)] for y in range(6)])
    np.testing.assert_allclose(means, brute)


def test_importance_favours_noise_and_edges():
    buffers = synthetic_item(0, height=24, width=24, ladder=[2]).buffers(4)
    flat = {k: np.full_like(v, 0.5) for k, v in buffers.items()}
    flat.update({k: np.zeros_like(v) for k, v in buffers.items() if k.endswith("_var")})
    noisy = {**flat, "color_var": flat["color_var"].copy()}
    noisy["color_var"][:, 12:] = 0.2
    imap = importance_map(noisy)
    assert imap.shape == (24, 24) and imap[:, 12:].min() > imap[:, :12].max()
    edged = {**flat, "depth": flat["depth"].copy()}
    edged["depth"][12:] = 3.0
    imap = importance_map(edged)
    assert imap[10:14].mean() > 10 * imap[:8].mean()
    assert np.isfinite(importance_map({**buffers, "color": np.full_like(buffers["color"], np.nan)})).all()
    real = importance_map(buffers)
    assert real.mean() == pytest.approx(1.0) and real.min() >= 0


def test_dart_throwing_follows_importance_and_spreads_out():
    scores = np.ones((40, 40))
    scores[:, 20:] = 9.0
    stats = DartStats()
    rng = np.random.default_rng(1)
    picks = np.concatenate([dart_throw(scores, 10, rng, 0.0, stats) for _ in range(100)])
    assert 0.85 < (picks[:, 1] >= 20).mean() < 0.95  # 9:1 odds
    assert stats.accepted == 1000 and stats.darts == stats.accepted + stats.rejected_importance
    spread = dart_throw(np.ones((40, 40)), 6, rng, 10.0, DartStats())
    d = np.hypot(*(spread[:, None] - spread[None]).transpose(2, 0, 1))
    assert d[~np.eye(6, dtype=bool)].min() >= 10
    crowded = DartStats()
    tight = dart_throw(np.ones((3, 3)), 20, rng, 5.0, crowded)  # cannot fit: the distance relaxes
    assert tight.shape == (20, 2) and crowded.relaxations >= 1 and crowded.rejected_distance > 0
    again = dart_throw(scores, 5, np.random.default_rng(7), 4.0, DartStats())
    assert np.array_equal(again, dart_throw(scores, 5, np.random.default_rng(7), 4.0, DartStats()))
    u = uniform_origins(scores, 500, rng)
    assert u.shape == (500, 2) and u.min() >= 0 and u[:, 0].max() <= 39 and 0.4 < (u[:, 1] >= 20).mean() < 0.6
