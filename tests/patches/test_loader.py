"""The DataLoader's batches: the same in the same order with 0 or 2 worker processes and when a
run resumes mid-way; load-time augmentation transforms each patch consistently."""
import numpy as np

from pipeline.patches.dataset import PatchChunks
from pipeline.patches.loader import batch_loader


def _take(it, n: int) -> list[dict]:
    return [next(it) for _ in range(n)]


def test_batches_do_not_depend_on_workers_or_resuming(patch_store):
    chunks = PatchChunks(patch_store)
    alone = _take(batch_loader(chunks, 4, seed=3), 6)
    two = _take(batch_loader(chunks, 4, seed=3, workers=2), 6)
    resumed = _take(batch_loader(chunks, 4, seed=3, start=4), 2)
    for a, b in zip(alone, two):
        assert all(np.array_equal(a[k], b[k]) for k in a)
    for a, b in zip(alone[4:], resumed):
        assert all(np.array_equal(a[k], b[k]) for k in a)
    assert not np.array_equal(alone[0]["color"], alone[1]["color"])


def test_load_time_augmentation_keeps_buffers_consistent(patch_store):
    chunks = PatchChunks(patch_store)
    plain = _take(batch_loader(chunks, 4, seed=3, augment=False), 3)
    aug = _take(batch_loader(chunks, 4, seed=3), 3)
    assert any(not np.array_equal(p["color"], a["color"]) for p, a in zip(plain, aug))
    for p, a in zip(plain, aug):
        for j in range(4):
            # luminance-free invariants: each augmented patch holds the same values, permuted / flipped
            for name in ("color", "reference", "normal", "depth"):
                assert np.allclose(np.sort(p[name][j].ravel()), np.sort(a[name][j].ravel()))
            # colour and its reference move together: their per-channel means pair up the same way
            assert np.allclose(np.sort(p["color"][j].mean(axis=(0, 1)) - p["reference"][j].mean(axis=(0, 1))),
                               np.sort(a["color"][j].mean(axis=(0, 1)) - a["reference"][j].mean(axis=(0, 1))),
                               atol=1e-5)
