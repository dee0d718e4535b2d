"""`mcdp submit / status / cancel` against a real Prefect server and `mcdp serve`, as a user runs
them (subprocesses, the console script)."""
import json
import re
import subprocess

from tests.conftest import tiny_config
from tests.flows.store_compare import assert_same_items
from tests.integration.conftest import MCDP, REPO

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
    assert "training" in res.stderr and "kernel_size must be odd" in res.stderr
    assert not (tmp_path / "work").exists()


def test_cancel_stops_a_running_flow_and_wait_exits_cancelled(served, tmp_path):
    cfg = tiny_config(tmp_path / "work", name="long")
    cfg.dataset.train_count = 500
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
