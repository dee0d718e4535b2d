"""Killing a dataset run midway and re-running gives the same store as an uninterrupted run."""
import json
import os
import signal
import subprocess
import sys
import time

import zarr

from pipeline.dataset import build_dataset, missing_items
from pipeline.store import DatasetStore, StoreError
from tests.conftest import REPO, tiny_config

VOLATILE = {"timings_s"}


def _contents(path: str) -> dict:
    store = DatasetStore(path)
    out = {}
    for i in store.complete_items():
        attrs = {k: v for k, v in store.item_attrs(i).items() if k not in VOLATILE}
        g = zarr.open_group(path, path=f"items/{i:06d}", mode="r")
        arrays = {name: g[name][...].tobytes() for name in ("A", "B", "reference")}
        out[i] = (json.dumps(attrs, sort_keys=True), arrays)
    return out


def _complete(path: str) -> list[int]:
    """Complete items of the store at ``path``; none while it is still being created."""
    try:
        return DatasetStore(path).complete_items()
    except StoreError:
        return []


def test_killed_run_resumes_to_identical_store(tiny_run_config, tiny_store, tmp_path):
    cfg_path = tmp_path / "run.json"
    cfg_path.write_text(tiny_run_config.model_dump_json())
    store_path = str(tmp_path / "killed.zarr")
    proc = subprocess.Popen([sys.executable, "-m", "pipeline.dataset", str(cfg_path), store_path],
                            cwd=REPO, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE,
                            env={**os.environ, "PYTHONPATH": str(REPO)})
    deadline = time.time() + 240
    while time.time() < deadline and proc.poll() is None:
        if _complete(store_path):  # kill at the first complete item
            break
        time.sleep(0.02)
    assert proc.poll() is None, f"run ended before it could be killed: {proc.stderr.read().decode()[-2000:]}"
    proc.send_signal(signal.SIGKILL)
    proc.wait()
    partial = DatasetStore(store_path)
    assert 1 <= len(partial.complete_items()) < 5
    assert missing_items(partial, tiny_run_config.dataset)
    build_dataset(store_path, tiny_run_config.dataset)
    resumed, reference = _contents(store_path), _contents(tiny_store)
    assert sorted(resumed) == sorted(reference) == list(range(5))
    for i in reference:
        assert resumed[i][0] == reference[i][0], f"item {i} attrs differ"
        for name, data in reference[i][1].items():
            assert resumed[i][1][name] == data, f"item {i} {name} differs"


def test_nothing_is_rerendered_when_complete(tiny_run_config, tiny_store, monkeypatch):
    from pipeline.dataset import build

    renders = []
    monkeypatch.setattr(build, "render_ladder", lambda *args, **kw: renders.append(args))
    before = _contents(tiny_store)
    build_dataset(tiny_store, tiny_run_config.dataset)
    assert renders == [] and _contents(tiny_store) == before


def test_a_build_of_some_splits_renders_only_those_and_a_later_one_the_rest(tmp_path):
    cfg = tiny_config(tmp_path).dataset
    path = str(tmp_path / "splits.zarr")
    build_dataset(path, cfg, splits=("train", "validation"))
    store = DatasetStore(path)
    assert store.complete_items("test") == [] and len(store.complete_items("train")) == 3
    first = {i: store.item_attrs(i)["timings_s"] for i in store.complete_items()}
    build_dataset(path, cfg)
    assert len(store.complete_items("test")) == 1
    assert {i: store.item_attrs(i)["timings_s"] for i in first} == first  # nothing rendered twice
