"""The end-to-end pipeline through Prefect (one shared ephemeral server)."""
import json

import numpy as np

from pipeline.store import DatasetStore
from schemas.report import EvaluationReport
from tests.conftest import tiny_config


def test_run_pipeline_end_to_end_through_prefect(prefect_harness, tmp_path):
    from prefect.client.orchestration import get_client

    from pipeline.flows.pipeline import run_pipeline

    cfg = tiny_config(tmp_path, name="e2e")
    out = run_pipeline(cfg)
    assert set(out) == {"store", "patches", "model", "report_html", "report_json"}
    store = DatasetStore(out["store"])
    assert len(store.complete_items()) == 5
    report = EvaluationReport.model_validate(json.loads(open(out["report_json"]).read()))
    methods = {r.method for r in report.results}
    assert {"noisy", "gaussian", "nlmeans", "kpcn"} <= methods  # NFOR is opted into in the config
    assert any(m.startswith("oidn-") for m in methods)
    assert report.stability, "the stability suite runs by default"
    assert {r.spp for r in report.results} == {2, 4, 8, 16}
    assert all(np.isfinite(r.relmse) for r in report.results)
    html = open(out["report_html"]).read()
    assert "<table" in html and "data:image/png;base64" in html

    async def _runs():
        async with get_client() as client:
            return await client.read_flow_runs()

    import asyncio

    runs = asyncio.run(_runs())
    names = {r.name for r in runs}
    states = {r.state_type.value for r in runs}
    assert len(runs) >= 5  # run-pipeline + four subflows
    assert states == {"COMPLETED"}, names
