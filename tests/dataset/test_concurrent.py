"""Two builds of one store started at the same moment: one renders, the other is refused in one
line naming the holder (or, started after the first finished, finds nothing to do); the store is
valid every time. And a lock a killed build left behind is taken over."""
import multiprocessing
import os
import signal
import subprocess
import sys

from pipeline.dataset import build_dataset
from pipeline.store import DatasetStore
from pipeline.store.lock import lock_path, store_lock
from schemas.render import ReferenceSettings, RenderSettings
from schemas.run import DatasetConfig, SpaceItems
from tests.conftest import REPO
from tests.dataset.builders import build_each

TRIALS = 20


def _tiny() -> DatasetConfig:
    from schemas.io import load

    space = load(REPO / "configs" / "perturbations" / "living_room.yaml")
    render = RenderSettings(width=16, height=16, spp_ladder=[1, 2], max_depth=4, reference_spp=4,
                            reference=ReferenceSettings(kind="path_traced", rel_mse_threshold=None))
    return DatasetConfig(spaces=[SpaceItems(space=space, train_count=1, validation_count=0, test_count=0)],
                         render=render)


def test_twenty_simultaneous_double_builds_leave_a_valid_store_each_time(tmp_path):
    cfg = _tiny()
    build_dataset(str(tmp_path / "warm.zarr"), cfg)  # the scene is authored into the cache once
    ctx = multiprocessing.get_context("spawn")
    barrier, results = ctx.Barrier(2), ctx.Queue()
    queues = [ctx.Queue(), ctx.Queue()]
    procs = [ctx.Process(target=build_each, args=(cfg.model_dump_json(), barrier, q, results)) for q in queues]
    for p in procs:
        p.start()
    try:
        assert [results.get(timeout=300) for _ in procs] == [("ready", "ok")] * 2
        refused = 0
        for trial in range(TRIALS):
            path = str(tmp_path / f"trial{trial}.zarr")
            for q in queues:
                q.put(path)
            outcomes = [results.get(timeout=300) for _ in procs]
            assert {p for p, _ in outcomes} == {path}
            messages = [m for _, m in outcomes]
            assert "ok" in messages, messages
            for m in messages:
                if m != "ok":
                    refused += 1
                    assert "\n" not in m and "is being written by another build (" in m, m
            store = DatasetStore(path)
            assert store.bad_items() == {} and store.complete_items() == [0], (trial, messages)
            assert not lock_path(path).exists()
        assert refused > 0  # the builds did overlap
    finally:
        for q in queues:
            q.put(None)
        for p in procs:
            p.join(timeout=60)
            if p.is_alive():
                p.kill()


def test_a_lock_left_by_a_killed_build_is_taken_over(tmp_path):
    path = str(tmp_path / "d.zarr")
    holder = subprocess.Popen([sys.executable, "-c", (
        "import sys, time; from pipeline.store.lock import store_lock\n"
        f"with store_lock({path!r}):\n    print('held', flush=True); time.sleep(600)")],
        cwd=REPO, stdout=subprocess.PIPE, env={**os.environ, "PYTHONPATH": str(REPO)})
    try:
        assert holder.stdout.readline().strip() == b"held"
        import pytest

        from pipeline.store import StoreError

        with pytest.raises(StoreError, match=rf"being written by another build \(pid {holder.pid} on "):
            with store_lock(path):
                pass
    finally:
        holder.send_signal(signal.SIGKILL)
        holder.wait()
    assert lock_path(path).exists()  # left behind, stale
    with store_lock(path):
        assert f'"pid": {os.getpid()}' in lock_path(path).read_text()
    assert not lock_path(path).exists()
