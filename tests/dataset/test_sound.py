"""The items a stage reads are every planned item of their split, each checked: a damaged or
missing one stops the stage naming it (training's validation items here; patches:
tests/patches/test_extract.py)."""
import json
import shutil

import pytest

from pipeline.dataset.sound import sound_items
from pipeline.flows.training import validation_store
from pipeline.store import DatasetStore, StoreError
from pipeline.train.validate import validation_items


def test_planned_items_of_a_split_are_checked(tiny_store, tmp_path):
    store = DatasetStore(tiny_store)
    assert sound_items(store, "train") == [0, 1, 2] and sound_items(store, "validation") == [3]
    copy = tmp_path / "d.zarr"
    shutil.copytree(tiny_store, copy)
    meta = copy / "items" / "000003" / "zarr.json"
    meta.write_text(json.dumps({**json.loads(meta.read_text()), "attributes": {}}))
    assert validation_store(str(copy)) == str(copy)  # planned validation items: not trained without them
    with pytest.raises(StoreError, match=r"1 of its 1 validation items cannot be read \(item 3: it has no attributes"):
        validation_items(str(copy))
    shutil.rmtree(copy / "items" / "000003")
    with pytest.raises(StoreError, match=r"item 3: absent"):
        sound_items(DatasetStore(str(copy)), "validation")
    assert sound_items(DatasetStore(str(copy)), "train") == [0, 1, 2]
