"""Newest model and newest complete dataset of a work directory."""
import os
import shutil
from pathlib import Path

from pipeline.catalog import is_complete, newest_complete_dataset, newest_model
from pipeline.store import DatasetStore


def test_newest_model_is_the_last_written_checkpoint(tmp_path):
    assert newest_model(str(tmp_path)) is None
    for i, name in enumerate(["b", "a", "c"]):
        path = tmp_path / name / "model" / "model.pt"
        path.parent.mkdir(parents=True)
        path.write_bytes(b"x")
        os.utime(path, (1000 + i, 1000 + i))
    (tmp_path / "d" / "model").mkdir(parents=True)
    (tmp_path / "d" / "model" / "last.pt").write_bytes(b"x")  # not a finished model
    assert newest_model(str(tmp_path)) == str(tmp_path / "c" / "model" / "model.pt")


def test_newest_complete_dataset_skips_incomplete_stores(tiny_store, tmp_path):
    assert newest_complete_dataset(str(tmp_path)) is None
    done = tmp_path / "done" / "dataset.zarr"
    shutil.copytree(tiny_store, done)
    assert is_complete(DatasetStore(str(done)))
    assert newest_complete_dataset(str(tmp_path)) == str(done)

    partial = tmp_path / "partial" / "dataset.zarr"
    shutil.copytree(tiny_store, partial)
    store = DatasetStore(str(partial))
    last = max(store.complete_items())
    shutil.rmtree(Path(partial) / "items" / f"{last:06d}", ignore_errors=True)
    store = DatasetStore(str(partial))
    assert not is_complete(store), "removing an item must make the store incomplete"
    assert newest_complete_dataset(str(tmp_path)) == str(done)
