import pickle

import numpy as np
import pytest
import zarr

from pipeline.patches.dataset import PatchChunks, iterate_batches
from pipeline.patches.extract import extract_patches
from schemas.run import PatchConfig


@pytest.fixture(scope="module")
def store(patch_items, tmp_path_factory) -> str:
    """45 patches: two full chunks and one of 13."""
    path = str(tmp_path_factory.mktemp("dataset") / "patches.zarr")
    extract_patches(patch_items, PatchConfig(size=8, per_item=5, seed=0), path)
    return path


def test_chunks_are_aligned_blocks(store):
    chunks = PatchChunks(store)
    group = zarr.open_group(store, mode="r")
    assert len(chunks) == 3 and chunks.count == 45
    assert [len(chunks[i]["color"]) for i in range(3)] == [16, 16, 13]
    assert np.array_equal(chunks[1]["albedo_var"], group["albedo_var"][16:32])
    assert np.array_equal(chunks[2]["reference"], group["reference"][32:45])
    with pytest.raises(IndexError):
        chunks[3]
    only = PatchChunks(store, ["color", "reference"])
    assert set(only[0]) == {"color", "reference"}
    clone = pickle.loads(pickle.dumps(chunks))
    assert np.array_equal(clone[0]["color"], chunks[0]["color"])


def test_rejects_other_groups(tmp_path):
    zarr.open_group(str(tmp_path / "g.zarr"), mode="w")
    with pytest.raises(ValueError, match="not a patch store"):
        PatchChunks(str(tmp_path / "g.zarr"))


def _keys(batch: dict[str, np.ndarray]) -> list[bytes]:
    return [patch.tobytes() for patch in batch["reference"]]


def test_batches_visit_every_patch_once_per_epoch(store):
    chunks = PatchChunks(store)
    every = {k for i in range(len(chunks)) for k in _keys(chunks[i])}
    # a pool of one chunk (16 patches), batches of 4: an epoch yields >= 32 patches, the rest carries
    it = iterate_batches(chunks, batch_size=4, seed=1, pool_chunks=1)
    batches = [next(it) for _ in range(8 + 45 * 5 // 4)]
    assert all(b["color"].shape == (4, 8, 8, 3) for b in batches)
    first = [k for b in batches[:8] for k in _keys(b)]
    assert len(set(first)) == 32
    counts = {}
    for k in (k for b in batches for k in _keys(b)):
        counts[k] = counts.get(k, 0) + 1
    assert set(counts) == every and max(counts.values()) - min(counts.values()) <= 2


def test_batches_are_seeded_and_endless(store):
    chunks = PatchChunks(store)
    a, b, c = (iterate_batches(chunks, 16, seed=s) for s in (7, 7, 8))
    first = [next(a) for _ in range(10)]
    assert all(np.array_equal(x["color"], next(b)["color"]) for x in first)
    assert not np.array_equal(first[0]["color"], next(c)["color"])


class _CountingChunks(PatchChunks):
    def __init__(self, path: str):
        super().__init__(path)
        self.reads: list[int] = []

    def __getitem__(self, i: int) -> dict[str, np.ndarray]:
        self.reads.append(i)
        return super().__getitem__(i)


def test_resuming_skips_batches_without_reading_them(store):
    chunks = _CountingChunks(store)
    full = iterate_batches(chunks, 4, seed=3, pool_chunks=1)
    expected = [next(full) for _ in range(30)]
    chunks.reads.clear()
    resumed = iterate_batches(chunks, 4, seed=3, pool_chunks=1, start=22)
    rest = [next(resumed) for _ in range(8)]
    assert all(np.array_equal(a[k], b[k]) for a, b in zip(expected[22:], rest) for k in a)
    assert len(chunks.reads) <= 8  # the pools of the last 8 batches, not the 22 skipped ones
