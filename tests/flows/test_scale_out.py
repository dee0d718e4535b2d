"""generate-dataset on a real dask.distributed cluster: same bytes as a serial run, and workers
killed with SIGKILL at random points never corrupt the store."""
import os
import random
import signal
import threading
import time

import pytest

from pipeline.store import DatasetStore
from tests.conftest import tiny_config
from tests.flows.store_compare import assert_same_items

TRIALS = 3


@pytest.fixture(scope="module")
def cluster(prefect_harness):
    """Two worker processes, one thread each; they report task runs to the test's server."""
    from distributed import Client, LocalCluster
    from prefect.settings import PREFECT_API_URL

    env = {"PREFECT_API_URL": PREFECT_API_URL.value(), "PREFECT_LOGGING_LEVEL": "WARNING",
           "PREFECT_SERVER_ANALYTICS_ENABLED": "false"}
    with LocalCluster(processes=True, n_workers=2, threads_per_worker=1, dashboard_address=":0",
                      env=env) as lc, Client(lc, set_as_default=False) as client:
        yield lc, client


def _on(cluster_address: str):
    from prefect_dask import DaskTaskRunner

    from pipeline.flows.dataset import generate_dataset

    return generate_dataset.with_options(task_runner=DaskTaskRunner(address=cluster_address))


def _assert_readable(path: str) -> None:
    """Every item is either complete and whole, or invisible to readers."""
    store = DatasetStore(path)
    assert store.attrs["format"] == "mcdp-dataset/1"
    complete = set(store.complete_items())
    for i in store.item_indices():
        if i in complete:
            item = store.read_item(i)
            assert item.halves["A"]["color"].shape == (4, 32, 32, 3) and item.reference.shape == (32, 32, 3)
        else:
            assert not store.is_complete(i)


def test_dask_run_is_bitwise_identical_to_serial(cluster, tiny_store, tmp_path):
    lc, client = cluster
    cfg = tiny_config(tmp_path)
    path = _on(lc.scheduler_address)(cfg, store_path=str(tmp_path / "dask.zarr"))
    assert_same_items(path, tiny_store)


def test_workers_killed_at_random_points_never_corrupt_the_store(cluster, tiny_store, tmp_path):
    lc, client = cluster
    flow = _on(lc.scheduler_address)
    cfg = tiny_config(tmp_path)
    rng = random.Random(7)
    t = time.perf_counter()
    flow(cfg, store_path=str(tmp_path / "warm.zarr"))
    run_s = time.perf_counter() - t
    for trial in range(TRIALS):
        client.wait_for_workers(2, timeout=120)
        victim = rng.choice(sorted(client.run(os.getpid).values()))
        killer = threading.Timer(rng.uniform(0.05, 1.0) * run_s, os.kill, (victim, signal.SIGKILL))
        path = str(tmp_path / f"trial{trial}.zarr")
        killer.start()
        try:
            flow(cfg, store_path=path)
        except Exception:  # a run may fail when its worker dies; the re-run below must finish it
            pass
        finally:
            killer.join()
        _assert_readable(path)
        flow(cfg, store_path=path)
        assert_same_items(path, tiny_store)


_SLOTS_HELD: list[int] = []


def _render_noting_gpu_slots(*args):
    """render_item, noting how many `gpu` slots are taken meanwhile (module level: Dask pickles
    it by reference, so the in-process worker appends to this module's list)."""
    from prefect.client.orchestration import get_client

    from pipeline.dataset import render_item

    with get_client(sync_client=True) as client:
        _SLOTS_HELD.append(client.read_global_concurrency_limit_by_name("gpu").active_slots)
    return render_item(*args)


def test_cuda_render_tasks_need_a_gpu_worker_and_a_gpu_slot(prefect_harness, tmp_path, monkeypatch):
    """With a CUDA variant each render task carries Dask resource GPU=1 and holds a `gpu` slot."""
    import asyncio

    from distributed import LocalCluster
    from distributed.diagnostics.plugin import SchedulerPlugin
    from prefect.client.orchestration import get_client

    import pipeline.dataset.workers as render_workers
    import pipeline.flows.dataset as dataset_flow
    from services.infra import ensure_gpu_limit

    class Restrictions(SchedulerPlugin):
        def __init__(self, scheduler):
            self.scheduler = scheduler
            self.seen: dict[str, dict | None] = {}

        def transition(self, key, start, finish, *args, **kwargs):
            if finish == "processing":
                self.seen[str(key)] = self.scheduler.tasks[key].resource_restrictions

    async def gpu_limit():
        async with get_client() as client:
            await ensure_gpu_limit(client, 1)
            return await client.read_global_concurrency_limit_by_name("gpu")

    asyncio.run(gpu_limit())
    _SLOTS_HELD.clear()
    monkeypatch.setattr(dataset_flow, "is_cuda", lambda variant: True)
    monkeypatch.setattr(render_workers, "render_item", _render_noting_gpu_slots)
    cfg = tiny_config(tmp_path)
    items = cfg.dataset.spaces[0]
    items.train_count, items.validation_count, items.test_count = 1, 1, 0
    with LocalCluster(processes=False, n_workers=1, threads_per_worker=1, dashboard_address=":0",
                      resources={"GPU": 1}) as lc:
        plugin = Restrictions(lc.scheduler)
        lc.scheduler.add_plugin(plugin)
        path = _on(lc.scheduler_address)(cfg, store_path=str(tmp_path / "gpu.zarr"))
    assert len(DatasetStore(path).complete_items()) == 2
    renders = {k: v for k, v in plugin.seen.items() if "render_item_task" in k}
    assert len(renders) == 2 and all(v == {"GPU": 1} for v in renders.values()), plugin.seen
    assert _SLOTS_HELD == [1, 1]  # each render held the one slot ...
    assert asyncio.run(gpu_limit()).active_slots == 0  # ... and gave it back
