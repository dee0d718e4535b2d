"""The store writes only where it can prove the directory is its own: anything else at the store
path survives, and a store that lost its root metadata is repaired, never wiped."""
import json
import shutil
from pathlib import Path

import numpy as np
import pytest
import zarr

from pipeline.store import PACKED_WIDTH, DatasetStore, StoreError


def _write(store: DatasetStore, index: int) -> None:
    rng = np.random.default_rng(index)
    store.write_item(index, {h: rng.random((2, 8, 8, PACKED_WIDTH), dtype=np.float32) for h in "AB"},
                     rng.random((8, 8, 3), dtype=np.float32), {"ladder": [1, 2], "split": "train"})


def _tree(path: Path) -> dict[str, bytes]:
    return {str(p.relative_to(path)): p.read_bytes() for p in sorted(path.rglob("*")) if p.is_file()}


def test_a_directory_that_is_not_a_store_survives(tmp_path):
    target = tmp_path / "precious"
    (target / "sub").mkdir(parents=True)
    (target / "thesis.tex").write_text("years of work")
    (target / "sub" / "data.bin").write_bytes(b"\x00\x01")
    before = _tree(target)
    with pytest.raises(StoreError, match=r"precious.* not an mcdp dataset store.*thesis\.tex.*another store path"):
        DatasetStore.create(str(target), {"fingerprint": "f"})
    with pytest.raises(StoreError, match="not an mcdp dataset store"):
        DatasetStore(str(target))
    assert _tree(target) == before


def test_files_and_other_zarr_groups_are_refused(tmp_path):
    (tmp_path / "file.zarr").write_text("x")
    with pytest.raises(StoreError, match="is a file"):
        DatasetStore.create(str(tmp_path / "file.zarr"), {"fingerprint": "f"})
    zarr.open_group(str(tmp_path / "patches.zarr"), mode="w", attributes={"format": "mcdp-patches/1"})
    before = _tree(tmp_path / "patches.zarr")
    with pytest.raises(StoreError, match="zarr group but not an mcdp dataset store"):
        DatasetStore.create(str(tmp_path / "patches.zarr"), {"fingerprint": "f"})
    assert _tree(tmp_path / "patches.zarr") == before


def test_an_empty_directory_becomes_a_store(tmp_path):
    (tmp_path / "empty").mkdir()
    store = DatasetStore.create(str(tmp_path / "empty"), {"fingerprint": "f"})
    _write(store, 0)
    assert DatasetStore(str(tmp_path / "empty")).complete_items() == [0]


@pytest.mark.parametrize("damage", ["deleted", "emptied"])
def test_a_store_without_root_metadata_is_repaired_from_its_items(tmp_path, damage):
    path = tmp_path / "d.zarr"
    store = DatasetStore.create(str(path), {"fingerprint": "f", "ladder": [1, 2]})
    for i in range(3):
        _write(store, i)
    items = _tree(path / "items")
    if damage == "deleted":
        (path / "zarr.json").unlink()
    else:
        (path / "zarr.json").write_text("")
    with pytest.raises(StoreError, match="re-run of the dataset .* repairs it"):
        DatasetStore(str(path))
    with pytest.raises(StoreError, match="fingerprint.*'f'.*this dataset's is g"):
        DatasetStore.create(str(path), {"fingerprint": "g"})
    repaired = DatasetStore.create(str(path), {"fingerprint": "f", "ladder": [1, 2]})
    assert repaired.attrs["ladder"] == [1, 2] and repaired.complete_items() == [0, 1, 2]
    assert _tree(path / "items") == items
    assert repaired.bad_items() == {}


def test_items_that_do_not_say_whose_they_are_are_not_adopted(tmp_path):
    path = tmp_path / "d.zarr"
    (path / "items" / "000000").mkdir(parents=True)
    (path / "items" / "000000" / "zarr.json").write_text(json.dumps({"zarr_format": 3, "node_type": "group"}))
    with pytest.raises(StoreError, match="none of its items says"):
        DatasetStore.create(str(path), {"fingerprint": "f"})
    assert (path / "items" / "000000" / "zarr.json").is_file()


def test_reopening_with_another_fingerprint_keeps_the_store(tmp_path):
    store = DatasetStore.create(str(tmp_path / "d.zarr"), {"fingerprint": "a"})
    _write(store, 0)
    before = _tree(tmp_path / "d.zarr")
    with pytest.raises(StoreError, match="different spec"):
        DatasetStore.create(str(tmp_path / "d.zarr"), {"fingerprint": "b"})
    assert _tree(tmp_path / "d.zarr") == before
    shutil.rmtree(tmp_path / "d.zarr")


def test_a_dataset_build_into_a_directory_that_is_not_a_store_exits_2_and_touches_nothing(tiny_run_config,
                                                                                           tmp_path, capsys):
    from pipeline.dataset.__main__ import main as dataset_main

    target = tmp_path / "notes"
    target.mkdir()
    (target / "keep.txt").write_text("mine")
    config = tmp_path / "run.json"
    config.write_text(tiny_run_config.model_dump_json())
    assert dataset_main([str(config), str(target)]) == 2
    assert "is not an mcdp dataset store" in capsys.readouterr().err
    assert _tree(target) == {"keep.txt": b"mine"}
