"""Items are verified on read: any change to what was written is refused, naming the item, and
one item's broken metadata never makes the rest of the store unreadable."""
import json
import os
import shutil
from pathlib import Path

import numpy as np
import pytest
import zarr

from pipeline.store import PACKED_WIDTH, DatasetStore, StoreError
from pipeline.store.layout import INCOMPLETE


def _store(path: Path, count: int = 3) -> DatasetStore:
    rng = np.random.default_rng(0)
    store = DatasetStore.create(str(path), {"fingerprint": "f"})
    for i in range(count):
        halves = {h: rng.random((3, 16, 16, PACKED_WIDTH), dtype=np.float32) for h in "AB"}
        store.write_item(i, halves, rng.random((16, 16, 3), dtype=np.float32),
                         {"ladder": [1, 2, 4], "split": "train", "nonfinite": {}, "reference": {"kind": "path_traced"}})
    return store


def _flip(path: Path, offset: int) -> None:
    data = bytearray(path.read_bytes())
    data[offset % len(data)] ^= 0x01
    path.write_bytes(bytes(data))


def _edit_json(path: Path, edit) -> None:
    doc = json.loads(path.read_text())
    edit(doc)
    path.write_text(json.dumps(doc))


ITEM = Path("items/000001")
CORRUPTIONS = {
    "flipped payload byte": (lambda g: _flip(g / "A/c/1/0/0/0", 100), "A"),
    "flipped header byte": (lambda g: _flip(g / "B/c/0/0/0/0", 3), "B"),
    "truncated chunk": (lambda g: (g / "reference/c/0/0/0").write_bytes((g / "reference/c/0/0/0").read_bytes()[:50]),
                        "reference"),
    "deleted chunk": (lambda g: os.remove(g / "B/c/2/0/0/0"), "B"),
    "chunk of another rung": (lambda g: shutil.copy(g / "A/c/0/0/0/0", g / "A/c/2/0/0/0"), "A"),
    "changed dtype": (lambda g: _edit_json(g / "A/zarr.json", lambda d: d.update(data_type="int32")), "A"),
    "deleted reference": (lambda g: shutil.rmtree(g / "reference"), "reference"),
    "unreadable array metadata": (lambda g: (g / "B/zarr.json").write_text("{"), "array B"),
    "empty item metadata": (lambda g: (g / "zarr.json").write_text(""), "metadata unreadable"),
    "attribute of the wrong type": (
        lambda g: _edit_json(g / "zarr.json", lambda d: d["attributes"].update(nonfinite="many")), "nonfinite"),
    "checksums removed": (lambda g: _edit_json(g / "zarr.json", lambda d: d["attributes"].pop("checksums")),
                          "checksums"),
}


@pytest.mark.parametrize("kind", sorted(CORRUPTIONS))
def test_a_changed_item_is_refused_and_the_others_stay_readable(tmp_path, kind):
    store = _store(tmp_path / "d.zarr")
    before = store.read_item(0)
    corrupt, named = CORRUPTIONS[kind]
    corrupt(tmp_path / "d.zarr" / ITEM)
    store = DatasetStore(str(tmp_path / "d.zarr"))
    reason = store.verify_item(1)
    assert reason is not None and named in reason, reason
    assert store.bad_items() == {1: reason}
    assert not store.is_complete(1)
    with pytest.raises(StoreError, match=r"item 1 of .* re-run of the dataset .* re-renders it"):
        store.read_item(1)
    assert store.item_indices() == [0, 1, 2]
    assert set(store.complete_items()) >= {0, 2}
    np.testing.assert_array_equal(store.read_item(0).halves["A"]["color"], before.halves["A"]["color"])
    assert store.verify_item(2) is None


def test_sound_items_verify_and_incomplete_ones_are_not_faults(tmp_path):
    store = _store(tmp_path / "d.zarr", count=2)
    assert store.bad_items() == {} and store.store_problems() == []
    assert [store.verify_item(i) for i in (0, 1)] == [None, None]
    _edit_json(tmp_path / "d.zarr" / ITEM / "zarr.json", lambda d: d["attributes"].pop("status"))
    assert store.verify_item(1) == INCOMPLETE
    assert store.bad_items() == {} and store.complete_items() == [0]
    with pytest.raises(StoreError, match="incomplete"):
        store.read_item(1)


def test_stray_entries_and_missing_items_metadata_break_nothing(tmp_path):
    _store(tmp_path / "d.zarr", count=2)
    items = tmp_path / "d.zarr" / "items"
    (items / "notes").mkdir()
    (items / "notes" / "zarr.json").write_text(json.dumps({"zarr_format": 3, "node_type": "group"}))
    (items / "17").mkdir()
    (items / "zarr.json").unlink()
    store = DatasetStore(str(tmp_path / "d.zarr"))
    assert store.item_indices() == [0, 1] and store.complete_items() == [0, 1]
    assert store.store_problems() == ["items/zarr.json is missing (plain zarr sees no items)"]
    assert store.stray_entries() == ["17", "notes"]
    DatasetStore.create(str(tmp_path / "d.zarr"), {"fingerprint": "f"})  # what a re-run does first
    assert (items / "zarr.json").is_file() and (items / "notes" / "zarr.json").is_file()
    (items / "zarr.json").write_text("{")
    assert "unreadable" in DatasetStore(str(tmp_path / "d.zarr")).store_problems()[0]
    DatasetStore.create(str(tmp_path / "d.zarr"), {"fingerprint": "f"})
    repaired = DatasetStore(str(tmp_path / "d.zarr"))
    assert repaired.store_problems() == [] and repaired.verify_item(1) is None
    assert zarr.open_group(str(tmp_path / "d.zarr"), path="items", mode="r").attrs is not None


def test_an_item_of_another_store_is_not_trusted(tmp_path):
    _store(tmp_path / "d.zarr", count=2)
    other = DatasetStore.create(str(tmp_path / "e.zarr"), {"fingerprint": "g"})
    rng = np.random.default_rng(1)
    other.write_item(1, {h: rng.random((3, 16, 16, PACKED_WIDTH), dtype=np.float32) for h in "AB"}, None,
                     {"ladder": [1, 2, 4], "split": "train"})
    shutil.rmtree(tmp_path / "d.zarr" / ITEM)
    shutil.copytree(tmp_path / "e.zarr" / ITEM, tmp_path / "d.zarr" / ITEM)
    assert "fingerprint g" in DatasetStore(str(tmp_path / "d.zarr")).verify_item(1)
