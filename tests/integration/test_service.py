"""`mcdp submit / status / cancel` against a real Prefect server and `mcdp serve`, as a user runs
them (subprocesses, the console script)."""
import json
import re
import subprocess

import pytest

from tests.conftest import tiny_config
from tests.flows.store_compare import assert_same_items
from tests.integration.conftest import MCDP, REPO, ZOMBIE_AFTER_S, wait_until

UUID_RE = re.compile(r"[0-9a-f]{8}-[0-9a-f]{4}-[0-9a-f]{4}-[0-9a-f]{4}-[0-9a-f]{12}")


def _last_json(out: str) -> dict:
    return json.loads(out.strip().splitlines()[-1])


def test_serve_registers_every_deployment(served):
    assert sorted(d.split("/")[1] for d in served.deployments) == sorted([
        "generate-dataset", "render-references", "extract-patches", "train", "scheduled-training", "evaluate",
        "nightly-evaluation", "denoise-store", "full-pipeline"])


def test_submit_wait_runs_to_completed_and_writes_the_store(served, tiny_store, tmp_path):
    spec = tmp_path / "cli.json"
    spec.write_text(tiny_config(tmp_path / "work", name="cli").model_dump_json())
    res = served.server.mcdp("submit", str(spec), "--deployment", "generate-dataset", "--wait")
    assert res.returncode == 0, res.stderr[-4000:]
    out = _last_json(res.stdout)
    assert out["state"] == "COMPLETED"
    assert out["url"] == f"{served.server.url}/runs/flow-run/{out['flow_run_id']}"
    assert "generate-dataset: Completed" in res.stderr
    assert_same_items(str(tmp_path / "work" / "cli" / "dataset.zarr"), tiny_store)

    res = served.server.mcdp("status", out["flow_run_id"])
    assert res.returncode == 0, res.stderr
    status = _last_json(res.stdout)
    assert status["state"] == "Completed"
    assert status["runs"][0]["tasks"] == {"COMPLETED": 5}


def test_invalid_spec_is_refused_before_anything_runs(served, tmp_path):
    cfg = tiny_config(tmp_path / "work", name="bad").model_dump(mode="json")
    cfg["training"]["kernel_size"] = 4
    spec = tmp_path / "bad.json"
    spec.write_text(json.dumps(cfg))
    res = served.server.mcdp("submit", str(spec))
    assert res.returncode == 2
    assert "training.kernel_size" in res.stderr and "3, 5, 7" in res.stderr
    assert not (tmp_path / "work").exists()


def test_cancel_stops_a_running_flow_and_wait_exits_cancelled(served, tmp_path):
    cfg = tiny_config(tmp_path / "work", name="long")
    cfg.dataset.spaces[0].train_count = 500
    spec = tmp_path / "long.json"
    spec.write_text(cfg.model_dump_json())
    proc = subprocess.Popen([MCDP, "submit", str(spec), "-d", "generate-dataset", "--wait"], cwd=REPO,
                            env=served.server.env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    seen = ""
    while "generate-dataset: Running" not in seen:
        line = proc.stderr.readline()
        assert line, f"submit ended before the run started: {seen}"
        seen += line
    res = served.server.mcdp("cancel", UUID_RE.search(seen).group(0))
    assert res.returncode == 0, res.stderr
    out, err = proc.communicate(timeout=180)
    assert proc.returncode == 3, seen + err
    assert _last_json(out)["state"] == "CANCELLED"


def _final_state(server, run_id: str) -> tuple[str, str]:
    from prefect.client.orchestration import get_client

    async def read():
        async with get_client() as client:
            return (await client.read_flow_run(run_id)).state

    state = wait_until(lambda: (s := server.call(read)) and s.is_final() and s, 60, "the run to end")
    return state.type.value, state.message or ""


def test_registration_is_idempotent_and_creates_automations_and_locked_pools(served):
    from prefect.client.orchestration import get_client

    res = served.server.mcdp("serve", "--no-work", "--config", str(served.root / "ui.json"), "--workdir",
                             str(served.root), "--zombie-after", str(ZOMBIE_AFTER_S))
    assert res.returncode == 0, res.stderr
    assert "created" not in res.stderr and "updated" not in res.stderr, res.stderr  # all there, unchanged

    async def read():
        async with get_client() as client:
            names = {a.name for a in await client.read_automations()}
            pool = await client.read_work_pool("mcdp-cpu")
            limit = await client.read_global_concurrency_limit_by_name("gpu")
        return names, pool, limit

    names, pool, limit = served.server.call(read)
    assert {"mcdp: resubmit crashed dataset runs", "mcdp: crash flow runs without heartbeats"} <= names
    assert set(pool.base_job_template["variables"]["properties"]) == {"working_dir", "stream_output"}
    assert limit.limit >= 1
    assert "IntegrityError" not in served.server.log.read_text()


def test_job_variables_beyond_working_dir_are_refused_by_the_server(served, tmp_path):
    from prefect.deployments import run_deployment
    from prefect.exceptions import PrefectHTTPStatusError

    config = tiny_config(tmp_path / "work", name="jobvars").model_dump(mode="json")

    async def create():
        return await run_deployment("generate-dataset/generate-dataset", parameters={"config": config},
                                    job_variables={"command": "echo pwned"}, timeout=0)

    with pytest.raises(PrefectHTTPStatusError, match="command"):
        served.server.call(create)


def test_a_scene_outside_the_scene_roots_is_refused_by_the_worker(served, tmp_path):
    cfg = tiny_config(tmp_path / "work", name="outside")
    cfg.dataset.spaces[0].space.scene = str(tmp_path / "elsewhere.usda")
    spec = tmp_path / "outside.json"
    spec.write_text(cfg.model_dump_json())
    res = served.server.mcdp("submit", str(spec), "-d", "generate-dataset", "--wait")
    assert res.returncode == 1, res.stderr[-3000:]
    state, message = _final_state(served.server, _last_json(res.stdout)["flow_run_id"])
    assert state == "FAILED" and "refused by the worker" in message
    assert "config.dataset.spaces.0.space.scene" in message and "built-in scenes" in message, message
    assert not (tmp_path / "work").exists()


def test_parameters_the_form_lets_through_are_refused_by_the_worker_at_once(served, tmp_path):
    from prefect.deployments import run_deployment

    cfg = tiny_config(tmp_path / "work", name="odd").model_dump(mode="json")
    cfg["training"]["finetune_loss"] = "mse"  # no finetune_steps: fine for the JSON schema, not for the model

    async def create():
        return await run_deployment("train-model/train", parameters={"config": cfg}, timeout=0)

    run = served.server.call(create)
    state, message = _final_state(served.server, str(run.id))
    assert state == "FAILED" and "config: training: " in message and "finetune_loss and finetune_steps" in message


def test_health_and_report_files_are_served_and_nothing_else(served):
    import urllib.error
    import urllib.request

    with urllib.request.urlopen(f"{served.http_url}/health", timeout=5) as r:
        assert r.status == 200
    (served.root / "work" / "page.html").parent.mkdir(parents=True, exist_ok=True)
    (served.root / "work" / "page.html").write_text("<html>ok</html>")
    with urllib.request.urlopen(f"{served.http_url}/files/work/page.html", timeout=5) as r:
        assert r.read() == b"<html>ok</html>"
    for path in ("/files/ui.json.bak", "/files/../../etc/passwd", "/files/work/", "/files/%2e%2e/%2e%2e/etc/hosts",
                 "/"):
        with pytest.raises(urllib.error.HTTPError) as exc:
            urllib.request.urlopen(f"{served.http_url}{path}", timeout=5)
        assert exc.value.code == 404, path
