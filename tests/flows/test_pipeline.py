"""The end-to-end pipeline through Prefect (one shared ephemeral server), then the flows that
build on its outputs: artifacts, nightly evaluation, scheduled training, store denoising and
`mcdp evaluate`."""
import asyncio
import json
import os
from pathlib import Path

import numpy as np
import pytest
import torch
from typer.testing import CliRunner

from pipeline.store import DatasetStore
from schemas.report import EvaluationReport, History
from tests.conftest import tiny_config


@pytest.fixture(scope="module")
def e2e(prefect_harness, tmp_path_factory):
    """One tiny run_pipeline; returns (config, outputs)."""
    from pipeline.flows.pipeline import run_pipeline

    cfg = tiny_config(tmp_path_factory.mktemp("e2e-work"), name="e2e")
    return cfg, run_pipeline(cfg)


def _read(reader: str, **kwargs):
    from prefect.client.orchestration import get_client

    async def go():
        async with get_client() as client:
            return await getattr(client, reader)(**kwargs)

    return asyncio.run(go())


def test_run_pipeline_end_to_end_through_prefect(e2e):
    cfg, out = e2e
    assert set(out) == {"store", "patches", "model", "report_html", "report_json"}
    store = DatasetStore(out["store"])
    assert len(store.complete_items()) == 5
    report = EvaluationReport.model_validate(json.loads(open(out["report_json"]).read()))
    methods = {r.method for r in report.results}
    assert {"noisy", "gaussian", "nlmeans", "nfor", "kpcn"} <= methods
    assert any(m.startswith("oidn-") for m in methods)
    assert report.stability, "the stability suite runs by default"
    assert sum(r.chosen for r in report.model_selection) == 1  # one scene, one chosen size
    assert {r.spp for r in report.results} == {2, 4, 8, 16}
    assert all(np.isfinite(r.relmse) for r in report.results)
    html = open(out["report_html"]).read()
    assert "<table" in html and "data:image/png;base64" in html

    assert os.path.exists(os.path.join(os.path.dirname(out["model"]), "best.pt"))  # validated on the store
    runs = _read("read_flow_runs")
    names = {_read("read_flow", flow_id=r.flow_id).name for r in runs}
    assert {"run-pipeline", "generate-dataset", "extract-patches", "train-model", "evaluate-model"} <= names
    assert {r.state_type.value for r in runs} == {"COMPLETED"}


def test_evaluation_publishes_the_headline_as_artifacts(e2e):
    from prefect.client.schemas.filters import ArtifactFilter, ArtifactFilterKey

    arts = _read("read_artifacts", artifact_filter=ArtifactFilter(key=ArtifactFilterKey(any_=[
        "evaluation-headline", "evaluation-results"])))
    by_key = {a.key: a for a in arts}
    assert set(by_key) == {"evaluation-headline", "evaluation-results"}
    assert "| spp |" in by_key["evaluation-headline"].data and "kpcn" in by_key["evaluation-headline"].data
    rows = by_key["evaluation-results"].data
    rows = json.loads(rows) if isinstance(rows, str) else rows
    assert {r["method"] for r in rows} >= {"noisy", "kpcn"}


def test_nightly_evaluation_appends_the_newest_model_to_the_history(e2e):
    from pipeline.flows.evaluation import nightly_evaluation

    cfg, out = e2e
    first = nightly_evaluation(cfg, date="2026-12-14")
    assert json.loads(open(first["report_json"]).read())["model"] == out["model"]
    second = nightly_evaluation(cfg, date="2026-12-15")
    assert first["history_index"] == second["history_index"]
    history = History.model_validate_json(open(os.path.join(cfg.work_dir, "nightly", "history.json")).read())
    assert [n.date for n in history.nights] == ["2026-12-14", "2026-12-15"]
    assert all(n.summary for n in history.nights)
    assert "2026-12-15" in open(second["history_index"]).read()


def test_training_flow_stops_early_on_the_validation_items(e2e):
    from pipeline.flows.training import train_model

    cfg, out = e2e
    wild = cfg.training.model_copy(update={"steps": 60, "learning_rate": 1.0, "loss": "mse", "validate_every": 1,
                                           "early_stopping_patience": 2})
    other = cfg.model_copy(update={"name": "early", "training": wild})
    model = train_model(other, patch_store=out["patches"], store_path=out["store"])
    log = json.load(open(os.path.join(os.path.dirname(model), "loss.json")))
    assert log["stopped_by"] == "early_stopping" and log["steps"] < 60 and log["steps_planned"] == 60
    best = log["best"]
    assert best["relmse"] == min(v["relmse"] for v in log["validations"]) and log["steps"] - best["step"] == 2
    assert torch.load(model, weights_only=True)["steps"] == best["step"]  # the run's model is best.pt


def test_scheduled_training_uses_the_newest_complete_dataset(e2e):
    from pipeline.flows.training import train_on_newest
    from pipeline.train.checkpoint import load_denoiser

    cfg, out = e2e
    other = cfg.model_copy(update={"name": "scheduled"})
    got = train_on_newest(other)
    assert got["store"] == out["store"]
    assert got["model"].startswith(os.path.join(cfg.work_dir, "scheduled", "model"))
    assert load_denoiser(got["model"]).steps == cfg.training.steps


def test_denoise_store_flow_writes_one_exr_per_item_and_spp_and_resumes(e2e, tmp_path):
    from pipeline.export.exr import read_exr
    from pipeline.flows.denoise import denoise_store

    cfg, out = e2e
    summary = json.loads(open(denoise_store(out["model"], out["store"], str(tmp_path))).read())
    store = DatasetStore(out["store"])
    assert len(summary["images"]) == len(store.complete_items("validation")) * 4
    first = summary["images"][0]
    img = read_exr(str(tmp_path / first["file"]))["color"]
    assert img.shape == (32, 32, 3) and np.isfinite(img).all()
    written = os.stat(tmp_path / first["file"]).st_mtime_ns
    again = json.loads(open(denoise_store(out["model"], out["store"], str(tmp_path))).read())
    assert "seconds" not in again["images"][0]  # kept, not recomputed
    assert os.stat(tmp_path / first["file"]).st_mtime_ns == written


def test_mcdp_evaluate_writes_a_report(e2e, tmp_path):
    from services.cli import app

    cfg, out = e2e
    spec = tmp_path / "run.json"
    cfg2 = cfg.model_copy(deep=True)
    cfg2.evaluation.stability.enabled = False
    cfg2.evaluation.methods = ["noisy", "kpcn"]
    spec.write_text(cfg2.model_dump_json())
    res = CliRunner().invoke(app, ["evaluate", str(spec), "--model", out["model"], "--store", out["store"],
                                   "--out", str(tmp_path / "report")])
    assert res.exit_code == 0, res.output
    paths = json.loads(res.stdout.strip().splitlines()[-1])
    report = EvaluationReport.model_validate_json(open(paths["report_json"]).read())
    assert {r.method for r in report.results} == {"noisy", "kpcn"}
    res = CliRunner().invoke(app, ["evaluate", str(spec), "--model", str(tmp_path / "missing.pt")])
    assert res.exit_code == 2 and "--model" in res.output


def test_models_retrain_writes_the_checkpoints_and_their_cards(e2e, tmp_path):
    from pipeline.train.checkpoint import load_denoiser
    from services.cli import app

    cfg, out = e2e
    spec = tmp_path / "library.json"
    spec.write_text(cfg.model_dump_json())
    res = CliRunner().invoke(app, ["models", "retrain", "--config", str(spec), "--out", str(tmp_path / "models"),
                                   "--feature-set", "albedo_normal"])
    assert res.exit_code == 0, res.output
    written = json.loads(res.stdout.strip().splitlines()[-1])["albedo_normal"]
    model = tmp_path / "models" / "library-albedo-normal.pt"
    assert written["model"] == str(model) and load_denoiser(str(model)).cfg.feature_set == "albedo_normal"
    card = json.loads((tmp_path / "models" / "library-albedo-normal.json").read_text())
    assert card["steps"] == cfg.training.steps and card["stopped_by"] == "steps"
    assert card["data"]["render_fingerprint"] == DatasetStore(out["store"]).attrs["fingerprint"]
    assert card["data"]["patches"]["count"] > 0 and card["validation"]["relmse"] > 0
    assert card["retrain"] == "mcdp models retrain --feature-set albedo_normal"
    assert "oidn" not in card


def test_models_retrain_fine_tunes_an_oidn_network_on_the_same_data(e2e, tmp_path):
    from pipeline.train.checkpoint import read_checkpoint
    from services.cli import app

    cfg, out = e2e
    spec = tmp_path / "library-oidn.json"
    spec.write_text(cfg.model_copy(update={"training": cfg.training.model_copy(
        update={"init_from": "oidn:rt_hdr_alb_nrm", "steps": 4, "batch_size": 4, "validate_every": 2})}
    ).model_dump_json())
    res = CliRunner().invoke(app, ["models", "retrain", "--oidn-config", str(spec), "--out", str(tmp_path / "models"),
                                   "--oidn", "rt_hdr", "--steps", "3", "--no-render", "--force"])
    assert res.exit_code == 0, res.output
    model = tmp_path / "models" / "library-rt-hdr.pt"  # the config's init_from is replaced per network
    assert json.loads(res.stdout.strip().splitlines()[-1])["rt_hdr"]["model"] == str(model)
    ckpt = read_checkpoint(str(model))
    assert ckpt["config"]["oidn_network"] == "rt_hdr" and ckpt["config"]["steps"] == 3
    card = json.loads((tmp_path / "models" / "library-rt-hdr.json").read_text())
    assert card["feature_set"] == "color" and card["retrain"] == "mcdp models retrain --oidn rt_hdr --steps 3"
    assert card["oidn"]["base"] == "oidn:rt_hdr" and "Apache License" in card["oidn"]["notice"]
    assert card["data"]["render_fingerprint"] == DatasetStore(out["store"]).attrs["fingerprint"]
    assert card["validation"]["relmse"] > 0 and card["validation_items"] == [3]  # the tiny store's one
    res = CliRunner().invoke(app, ["models", "retrain", "--oidn", "rt_hdr_huge"])
    assert res.exit_code == 2 and "--oidn" in res.output and "rt_hdr_alb_nrm_small" in res.output


def test_a_fine_tune_not_better_than_stock_is_not_shipped(e2e, tmp_path):
    """Three steps at a rate that wrecks the weights: no checkpoint beats stock OIDN on
    validation, so nothing is written to models/ (the run keeps it; --force would write it)."""
    from services.cli import app

    cfg, _ = e2e
    spec = tmp_path / "library-oidn.json"
    spec.write_text(cfg.model_copy(update={"training": cfg.training.model_copy(
        update={"init_from": "oidn:rt_hdr", "steps": 3, "batch_size": 4, "validate_every": 1,
                "learning_rate": 0.05, "ema_decay": None})}).model_dump_json())
    res = CliRunner().invoke(app, ["models", "retrain", "--oidn-config", str(spec), "--out", str(tmp_path / "models"),
                                   "--oidn", "rt_hdr", "--no-render"])
    assert res.exit_code == 0, res.output
    out = json.loads(res.stdout.strip().splitlines()[-1])["rt_hdr"]
    assert out["shipped"] is False and out["model"] is None and not (tmp_path / "models").exists()
    assert out["not_better"] == ["no checkpoint scored better than step 0 (the start) on validation"]
    assert Path(out["run"]).is_file() and "not shipped" in res.output
