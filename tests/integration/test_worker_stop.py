"""A worker stopped mid-run never orphans it: SIGTERM (what `docker compose stop` sends) and
SIGKILL (a dead machine; found by the heartbeat automation) both end the run Crashed, the
resubmission automation queues it again, another worker resumes it from the store, and the
store is bitwise equal to an uninterrupted render (``tiny_store``)."""
from __future__ import annotations

import json
import re

import pytest

from pipeline.store import DatasetStore
from tests.conftest import tiny_config
from tests.flows.store_compare import assert_same_items
from tests.integration.conftest import ZOMBIE_AFTER_S, kill_tree, wait_until

pytestmark = pytest.mark.pipeline_data


def _submit(registered, tmp_path, name: str) -> tuple[str, str]:
    spec = tmp_path / f"{name}.json"
    spec.write_text(tiny_config(tmp_path / "work", name=name).model_dump_json())
    res = registered.server.mcdp("submit", str(spec), "-d", "generate-dataset")
    assert res.returncode == 0, res.stderr[-3000:]
    return json.loads(res.stdout.splitlines()[-1])["flow_run_id"], str(tmp_path / "work" / name / "dataset.zarr")


def _complete(store: str) -> int:
    try:
        return len(DatasetStore(store).complete_items())
    except Exception:  # not created yet
        return 0


def _state(registered, run_id: str) -> str:
    res = registered.server.mcdp("status", run_id)
    return json.loads(res.stdout.splitlines()[-1])["state"] if res.returncode == 0 else "?"


def _resumed_to_completion(registered, run_id: str, store: str, tiny_store: str) -> list[str]:
    """The other worker finishes the resubmitted run; the store equals the uninterrupted one."""
    wait_until(lambda: _state(registered, run_id) in ("Completed", "Failed"), 240, "the resubmitted run to end",
               poll_s=1)
    history = registered.server.states(run_id)
    assert history[-1] == "COMPLETED:Completed", history
    assert_same_items(store, tiny_store)
    return history


def _crashed_then_resubmitted(history: list[str]) -> bool:
    text = " ".join(history)
    return re.search(r"CRASHED:Crashed SCHEDULED:AwaitingRetry( \S+)* COMPLETED:Completed$", text) is not None


def test_sigterm_marks_the_run_crashed_and_it_resumes_on_another_worker(registered, start_worker, tiny_store,
                                                                        tmp_path):
    worker = start_worker("--pool", "cpu")
    run_id, store = _submit(registered, tmp_path, "term")
    wait_until(lambda: _complete(store) >= 1, 240, "the first rendered item")
    worker.proc.terminate()
    assert worker.proc.wait(timeout=60) == 0, worker.output()[-3000:]
    assert f"stopping 1 flow run(s) still running: {run_id}" in worker.output()
    assert 1 <= _complete(store) < 5, "the run was not stopped mid-way"
    start_worker("--pool", "cpu")
    history = _resumed_to_completion(registered, run_id, store, tiny_store)
    assert _crashed_then_resubmitted(history), history


def test_sigkill_is_found_by_missing_heartbeats_and_the_run_resumes(registered, start_worker, tiny_store, tmp_path):
    worker = start_worker("--pool", "cpu")
    run_id, store = _submit(registered, tmp_path, "kill")
    wait_until(lambda: _complete(store) >= 1, 240, "the first rendered item")
    kill_tree(worker.proc)  # the worker and its flow-run processes, as `docker kill` does
    assert _complete(store) < 5, "the run finished before it was killed"
    assert _state(registered, run_id) == "Running"  # nobody is left to say otherwise
    start_worker("--pool", "cpu")
    wait_until(lambda: "CRASHED:Crashed" in registered.server.states(run_id), ZOMBIE_AFTER_S + 60,
               "the heartbeat automation to mark the run Crashed", poll_s=2)
    history = _resumed_to_completion(registered, run_id, store, tiny_store)
    assert _crashed_then_resubmitted(history), history
