import numpy as np
import pytest
import zarr

from pipeline.store import DatasetStore, StoreError, buffer_names, buffer_slices, packed_channels
from pipeline.store.item import FEATURE_CHANNELS, PACKED_WIDTH, pack_half, unpack_half


def _halves(rng, L=3, H=8, W=6):
    return {h: {n: rng.random((L, H, W, FEATURE_CHANNELS[n.removesuffix("_var")]), dtype=np.float32)
                for n in buffer_names()} for h in "AB"}


def test_items_become_visible_only_when_complete(tmp_path):
    rng = np.random.default_rng(0)
    store = DatasetStore.create(str(tmp_path / "d.zarr"), {"fingerprint": "f"})
    halves = _halves(rng)
    # a dead writer's leftover: the group exists with what write_item records first, arrays partly written,
    # no status
    g = zarr.open_group(store.path, path="items/000002", mode="w", attributes={"index": 2, "fingerprint": "f"})
    g.create_array("A", data=pack_half(halves["A"]))
    store.write_item(1, halves, rng.random((8, 6, 3), dtype=np.float32), {"ladder": [1, 2, 4], "split": "train"})
    assert store.item_indices() == [1, 2]
    assert store.complete_items() == [1]
    with pytest.raises(StoreError, match="incomplete"):
        store.read_item(2)
    store.write_item(2, halves, None, {"ladder": [1, 2, 4], "split": "validation"})
    assert store.complete_items("validation") == [2]
    item = store.read_item(1)
    for h in "AB":
        for n in buffer_names():
            assert np.array_equal(item.halves[h][n], halves[h][n])
    full = item.buffers(4)
    assert np.allclose(full["color"], 0.5 * (halves["A"]["color"][1] + halves["B"]["color"][1]))
    assert np.allclose(full["color_var"], 0.25 * (halves["A"]["color_var"][1] + halves["B"]["color_var"][1]))


def test_packed_halves_round_trip_and_name_their_channels():
    rng = np.random.default_rng(1)
    bufs = _halves(rng)["A"]
    packed = pack_half(bufs)
    assert packed.shape == (3, 8, 6, PACKED_WIDTH) and PACKED_WIDTH == 22
    views = unpack_half(packed)
    assert list(views) == buffer_names()
    for n in buffer_names():
        assert np.array_equal(views[n], bufs[n]) and np.shares_memory(views[n], packed)
    names = packed_channels()
    assert len(names) == PACKED_WIDTH and names[:6] == ["color.R", "color.G", "color.B",
                                                         "color_var.R", "color_var.G", "color_var.B"]
    assert names[buffer_slices()["depth_var"]] == ["depth_var.T"]


def test_plain_zarr_reads_the_layout(tiny_store):
    root = zarr.open_group(tiny_store, mode="r")
    assert root.attrs["format"] == "mcdp-dataset/1" and root.attrs["layout_version"] == 2
    item = root["items/000000"]
    assert item.attrs["status"] == "complete"
    L = len(root.attrs["ladder"])
    h, w = root.attrs["resolution"]
    a = item["A"]
    assert a.shape == item["B"].shape == (L, h, w, 22)
    assert a.attrs["channels"] == packed_channels()
    start, stop = a.attrs["buffers"]["depth_var"]
    assert a[..., start:stop].shape == (L, h, w, 1)
    assert item["reference"].shape == (h, w, 3)
    assert a.chunks == (1, h, w, 22)  # one chunk per rung
    assert np.array_equal(a[..., 0:3], DatasetStore(tiny_store).read_item(0).halves["A"]["color"])


def test_store_of_another_layout_is_refused(tmp_path):
    zarr.open_group(str(tmp_path / "old.zarr"), mode="w", attributes={"format": "mcdp-dataset/1", "fingerprint": "f"})
    with pytest.raises(StoreError, match="layout 1"):
        DatasetStore(str(tmp_path / "old.zarr"))


def test_store_refuses_other_spec_and_non_stores(tmp_path):
    DatasetStore.create(str(tmp_path / "d.zarr"), {"fingerprint": "a"})
    with pytest.raises(StoreError, match="different spec"):
        DatasetStore.create(str(tmp_path / "d.zarr"), {"fingerprint": "b"})
    with pytest.raises(StoreError, match="no dataset store"):
        DatasetStore(str(tmp_path / "missing.zarr"))


def test_a_store_of_another_layout_is_refused_naming_the_command(tmp_path):
    path = str(tmp_path / "old.zarr")
    zarr.open_group(path, mode="w", attributes={"format": "mcdp-dataset/1", "fingerprint": "f"})  # layout 1
    with pytest.raises(StoreError, match=r"item layout 1, this code reads layout 2 .*python -m pipeline.dataset "
                                         r"CONFIG NEW_STORE"):
        DatasetStore(path)
