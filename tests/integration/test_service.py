"""`mcdp submit / status / cancel` against a real Prefect server (`mcdp server`) and `mcdp serve`,
as a user runs them (subprocesses, the console script): every deployment with the defaults it
is registered with (the shipped quickstart, sizes cut), the shipped configs' training, what the
server refuses, and what answers when the URL is not a Prefect API."""
import json
import re
import subprocess

import pytest

from tests.conftest import tiny_config
from tests.flows.store_compare import assert_same_items
from tests.integration.conftest import MCDP, REPO, ZOMBIE_AFTER_S, final_state, flow_run

UUID_RE = re.compile(r"[0-9a-f]{8}-[0-9a-f]{4}-[0-9a-f]{4}-[0-9a-f]{4}-[0-9a-f]{12}")


def _last_json(out: str) -> dict:
    return json.loads(out.strip().splitlines()[-1])


def test_serve_registers_every_deployment(served):
    assert sorted(d.split("/")[1] for d in served.deployments) == sorted([
        "generate-dataset", "render-references", "extract-patches", "train", "scheduled-training", "evaluate",
        "nightly-evaluation", "denoise-store", "full-pipeline"])


def test_submit_wait_runs_to_completed_and_writes_the_store(served, tiny_store, tmp_path):
    from services.runs import duration

    spec = tmp_path / "cli.json"
    spec.write_text(tiny_config(tmp_path / "work", name="cli").model_dump_json())
    res = served.server.mcdp("submit", str(spec), "--deployment", "generate-dataset", "--wait")
    assert res.returncode == 0, res.stderr[-4000:]
    out = _last_json(res.stdout)
    assert out["state"] == "COMPLETED"
    assert out["url"] == f"{served.server.url}/runs/flow-run/{out['flow_run_id']}"
    assert_same_items(str(tmp_path / "work" / "cli" / "dataset.zarr"), tiny_store)
    # the run's own time, as the server counts it: not the time since submission (worker pickup,
    # process start), which is what an elapsed-time column showed
    run = flow_run(served.server, out["flow_run_id"])
    took = run.total_run_time.total_seconds()
    assert f"generate-dataset: Completed in {duration(took)}" in res.stderr, res.stderr[-2000:]
    assert 0 < took < (run.end_time - run.created).total_seconds()

    res = served.server.mcdp("status", out["flow_run_id"])
    assert res.returncode == 0, res.stderr
    status = _last_json(res.stdout)
    assert status["state"] == "Completed"
    assert status["runs"][0]["tasks"] == {"COMPLETED": 5}
    assert status["runs"][0]["run_time_s"] == pytest.approx(took, abs=1e-3)


#: Every registered deployment, in waves: each finds what it needs in the waves before, and the
#: runs of a wave write different outputs (so they run at once).
WAVES = (("generate-dataset",), ("render-references", "extract-patches"), ("train",),
         ("evaluate", "denoise-store", "nightly-evaluation"), ("scheduled-training",), ("full-pipeline",))


def test_every_deployment_runs_with_the_defaults_it_is_registered_with(served):
    """What a schedule or the UI's Quick run starts: no parameters but the registered ones (the
    shipped quickstart, sizes cut; its training fine-tunes OIDN's rt_hdr_alb_nrm)."""
    from prefect.deployments import run_deployment

    from pipeline.train.checkpoint import read_checkpoint
    from services.deployments import lookup

    assert sorted(n for wave in WAVES for n in wave) == sorted(d.split("/")[1] for d in served.deployments)
    for wave in WAVES:
        async def create(names: tuple[str, ...] = wave):
            return [await run_deployment(lookup(n).full_name, timeout=0) for n in names]

        for name, run in zip(wave, served.server.call(create)):
            state, message = final_state(served.server, str(run.id), timeout=600)
            assert state == "COMPLETED", f"{name}: {state} {message}"
    model = read_checkpoint(str(served.work_dir / "served" / "model" / "model.pt"))
    assert model["config"]["oidn_network"] == "rt_hdr_alb_nrm"  # the quickstart's start, kept
    assert (served.work_dir / "served" / "denoised").is_dir() and (served.work_dir / "nightly" / "index.html").is_file()


@pytest.mark.parametrize("config", ["quickstart.yaml", "library.yaml"])
def test_the_shipped_configs_train_through_the_service(served, config, tiny_store, tmp_path):
    """`mcdp submit configs/X.yaml -d train`, sizes cut (steps, where outputs go) and nothing the
    test is about: the quickstart fine-tunes OIDN's network, the library trains its own U-Net."""
    from pipeline.patches.extract import extract_store
    from pipeline.store import DatasetStore
    from pipeline.train.checkpoint import read_checkpoint
    from schemas.run import PatchConfig

    patches = str(tmp_path / "patches.zarr")
    extract_store(DatasetStore(tiny_store), PatchConfig(size=16, per_item=4), patches)
    res = served.server.mcdp("submit", str(REPO / "configs" / config), "-d", "train", "--wait",
                             "-p", f"config.work_dir={tmp_path}", "-p", "config.training.steps=3",
                             "-p", f"patch_store={patches}", "-p", f"store_path={tiny_store}")
    assert res.returncode == 0, res.stderr[-4000:]
    model = read_checkpoint(str(tmp_path / config.removesuffix(".yaml") / "model" / "model.pt"))
    field, value = {"quickstart.yaml": ("oidn_network", "rt_hdr_alb_nrm"), "library.yaml": ("backbone", "unet")}[config]
    assert model["steps"] == 3 and model["config"][field] == value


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


def test_registration_is_idempotent_and_creates_automations_and_locked_pools(served):
    from prefect.client.orchestration import get_client

    res = served.server.mcdp("serve", "--no-work", "--config", str(served.root / "served.json"), "--workdir",
                             str(served.root), "--zombie-after", str(ZOMBIE_AFTER_S))
    assert res.returncode == 0, res.stderr
    assert "created" not in res.stderr and "updated" not in res.stderr, res.stderr  # all there, unchanged

    async def read():
        async with get_client() as client:
            names = {a.name for a in await client.read_automations()}
            pool = await client.read_work_pool("mcdp-cpu")
            limit = await client.read_global_concurrency_limit_by_name("gpu")
            scheduled = [await client.read_deployment_by_name(name) for name in
                         ("scheduled-training/scheduled-training", "nightly-evaluation/nightly-evaluation")]
        return names, pool, limit, scheduled

    names, pool, limit, scheduled = served.server.call(read)
    assert [[s.active for s in d.schedules] for d in scheduled] == [[False], [False]]  # paused: no --schedules on
    assert {"mcdp: resubmit crashed dataset runs", "mcdp: crash flow runs without heartbeats"} <= names
    assert set(pool.base_job_template["variables"]["properties"]) == {"working_dir", "stream_output"}
    assert limit.limit >= 1
    assert "IntegrityError" not in served.server.log.read_text()


def test_job_variables_beyond_working_dir_are_refused_by_the_server(served, tmp_path):
    from prefect.deployments import run_deployment
    from prefect.exceptions import PrefectHTTPStatusError

    config = {"dataset": tiny_config(tmp_path / "work", name="jobvars").model_dump(mode="json")["dataset"]}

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
    state, message = final_state(served.server, _last_json(res.stdout)["flow_run_id"])
    assert state == "FAILED" and "refused by the worker" in message
    assert "config.dataset.spaces.0.space.scene" in message and "built-in scenes" in message, message
    assert not (tmp_path / "work").exists()


@pytest.mark.parametrize(("config", "expected"), [
    ({"training": {"finetune_loss": "mse"}}, "finetune_loss and finetune_steps"),  # fine for the JSON Schema
    ({"dataset": {"space": "kitchen", "render": {"width": 8192, "height": 8192, "spp_ladder": [4096]}}},
     "above the maximum"),  # the render budget: width x height x spp
    ({"dataset": {"space": "kitchen", "train_count": 0, "validation_count": 0, "test_count": 0}}, "at least one item"),
], ids=["finetune-pair", "render-budget", "no-items"])
def test_cross_field_errors_are_refused_by_the_server_and_no_run_is_created(served, config, expected):
    from prefect.client.orchestration import get_client
    from prefect.deployments import run_deployment
    from prefect.exceptions import PrefectHTTPStatusError

    deployment = "train-model/train" if "training" in config else "generate-dataset/generate-dataset"

    async def runs() -> int:
        async with get_client() as client:
            return await client.count_flow_runs()

    async def create():
        return await run_deployment(deployment, parameters={"config": config}, timeout=0)

    before = served.server.call(runs)
    with pytest.raises(PrefectHTTPStatusError, match="422") as exc:
        served.server.call(create)
    detail = exc.value.response.json()["detail"]
    assert detail.startswith("refused by the mcdp server, no flow run created: config: ") and expected in detail, detail
    assert served.server.call(runs) == before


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
