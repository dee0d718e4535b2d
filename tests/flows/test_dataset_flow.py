"""generate-dataset on local worker processes: the same bytes as a serial run, and never more
render task runs Running at once than there are workers to render them."""
import asyncio

from tests.conftest import tiny_config
from tests.flows.store_compare import assert_same_items


def _task_runs(flow_run_id) -> list:
    from prefect.client.orchestration import get_client
    from prefect.client.schemas.filters import FlowRunFilter, FlowRunFilterId

    async def go():
        async with get_client() as client:
            return await client.read_task_runs(flow_run_filter=FlowRunFilter(id=FlowRunFilterId(any_=[flow_run_id])))

    return asyncio.run(go())


def _max_overlap(runs) -> int:
    """Most task runs whose Running intervals overlap at one instant."""
    events = sorted([(r.start_time, 1) for r in runs] + [(r.end_time, -1) for r in runs], key=lambda e: (e[0], e[1]))
    now = peak = 0
    for _, step in events:
        now += step
        peak = max(peak, now)
    return peak


def test_two_local_workers_render_the_serial_store(prefect_harness, tiny_store, tmp_path):
    from pipeline.flows.dataset import generate_dataset

    cfg = tiny_config(tmp_path)
    state = generate_dataset(cfg, store_path=str(tmp_path / "two.zarr"), workers=2, return_state=True)
    assert_same_items(state.result(), tiny_store)
    runs = [r for r in _task_runs(state.state_details.flow_run_id) if r.name.startswith("render-item-")]
    assert len(runs) == 5 and all(r.state_type.value == "COMPLETED" for r in runs)
    assert _max_overlap(runs) == 2  # both workers busy, and no task waiting while marked Running


def test_a_worker_process_loads_scenes_with_exr_textures():
    """A worker's set-up must leave Mitsuba able to read EXR images (the sky of reading_room): a
    one-thread Dr.Jit pool once deadlocked there."""
    import subprocess
    import sys

    from tests.conftest import REPO

    code = ("from pipeline.dataset.workers import _init_worker; _init_worker(); "
            "from pipeline.core.variant import select_variant; select_variant(); "
            "from pipeline.scenes import build_scene, load_scene; "
            "build_scene(load_scene('reading_room'), 8, 8, {'type': 'path'}); print('built')")
    done = subprocess.run([sys.executable, "-c", code], cwd=REPO, capture_output=True, text=True, timeout=180)
    assert done.returncode == 0 and "built" in done.stdout, done.stderr[-2000:]


def test_a_render_failing_on_input_is_not_retried_and_any_other_failure_is(prefect_harness, tmp_path, monkeypatch):
    from pipeline.dataset import workers
    from pipeline.flows.dataset import generate_dataset
    from schemas.io import SpecError

    for error, attempts in ((SpecError("scene: no such file; restore it"), 1), (RuntimeError("worker died"), 3)):
        calls = []

        def failing(store, cfg, item, error=error, calls=calls):
            calls.append(item.index)
            raise error

        monkeypatch.setattr(workers, "render", failing)
        state = generate_dataset(tiny_config(tmp_path), store_path=str(tmp_path / f"{attempts}.zarr"), workers=1,
                                 return_state=True)
        _delete_flow_run(state.state_details.flow_run_id)  # the session's server keeps only runs that passed
        assert state.is_failed() and calls == [0] * attempts, (error, calls)


def _delete_flow_run(flow_run_id) -> None:
    from prefect.client.orchestration import get_client

    async def go():
        async with get_client() as client:
            await client.delete_flow_run(flow_run_id)

    asyncio.run(go())
