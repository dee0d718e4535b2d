"""The evaluate-model flow through Prefect: the held-out render, each sweep model's training and
the scoring are tasks of their own, the scoring last."""
import asyncio
import os
import shutil

import pytest

from schemas.report import EvaluationReport

pytestmark = pytest.mark.pipeline_data


def _task_runs(flow_run_id):
    from prefect.client.orchestration import get_client
    from prefect.client.schemas.filters import FlowRunFilter, FlowRunFilterId

    async def go():
        async with get_client() as client:
            return await client.read_task_runs(flow_run_filter=FlowRunFilter(id=FlowRunFilterId(any_=[flow_run_id])))

    return asyncio.run(go())


def test_evaluate_model_runs_render_train_and_score_as_separate_tasks(prefect_harness, tiny_run_config, tiny_store,
                                                                      tmp_path):
    from pipeline.flows.evaluation import evaluate_model
    from pipeline.patches.extract import extract_patches
    from pipeline.paths import RunPaths
    from pipeline.store import DatasetStore
    from pipeline.train.loop import train
    from tests.evaluate.conftest import TINY_TRAINING

    cfg = tiny_run_config.model_copy(deep=True)
    cfg.name, cfg.work_dir = "flow", str(tmp_path)
    cfg.training = TINY_TRAINING
    cfg.evaluation.methods = ["noisy", "oidn-high-clean", "kpcn"]
    cfg.evaluation.timing_size = 32
    cfg.evaluation.model_sweep.enabled = True
    paths = RunPaths.of(cfg)
    copy = str(tmp_path / "store" / "dataset.zarr")  # its own held-out cache beside it: rendered here
    shutil.copytree(tiny_store, copy)
    store = DatasetStore(copy)
    extract_patches([store.read_item(i) for i in store.complete_items("train")], cfg.patches, paths.patches)
    model = train(paths.patches, TINY_TRAINING, paths.model_dir)

    state = evaluate_model(cfg, model_path=model, store_path=copy, return_state=True)
    out = state.result()
    report = EvaluationReport.model_validate_json(open(out["report_json"]).read())
    assert any(i.held_out for i in report.items) and len(report.model_selection) == 2
    assert os.path.isdir(tmp_path / "store" / "held-out")  # beside the store: later evaluations reuse it

    runs = {r.name: r for r in _task_runs(state.state_details.flow_run_id)}
    assert set(runs) == {"render-held-out-0", "train-sweep-b1-c4-k3", "train-sweep-b1-c8-k3", "evaluate"}
    assert {r.state_type.value for r in runs.values()} == {"COMPLETED"}
    scoring = runs["evaluate"]
    assert all(r.end_time <= scoring.start_time for name, r in runs.items() if name != "evaluate")
