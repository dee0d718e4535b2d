"""`mcdp references plan` through typer's runner on a fresh app."""
import json

import typer
import yaml
from typer.testing import CliRunner

from services.cli_references import register
from tests.conftest import REPO
from tests.references.conftest import living_room_space

runner = CliRunner()


def _app() -> typer.Typer:
    app = typer.Typer()
    register(app)
    return app


def test_plan_prints_a_table_and_one_json_line(tmp_path):
    spec = tmp_path / "space.yaml"
    spec.write_text(yaml.safe_dump(living_room_space("diffuse", 1.0).model_dump(mode="json")))
    res = runner.invoke(_app(), ["references", "plan", str(spec), "--threshold", "0.05",
                                 "--max-spp", "64", "--probe-resolution", "16"])
    assert res.exit_code == 0, res.output
    out = json.loads(res.stdout.strip().splitlines()[-1])
    # a bare space plans its default dataset: 6 train (NFOR-style), 1 validation and 2 test items
    assert [p["split"] for p in out["items"]] == ["train"] * 6 + ["validation"] + ["test"] * 2
    assert out["threshold"] == 0.05 and out["max_spp"] == 64
    assert all(p["kind"] == "nfor" and p["spp"] == 128 for p in out["items"][:6])
    assert all(p["kind"] == "path_traced" and p["spp"] <= 64 for p in out["items"][6:])
    assert out["total_samples"] == sum(p["samples"] for p in out["items"])
    assert 0 < out["reference_share"] < 1 and "references take an estimated" in res.stderr
    assert "64x64, probes 16 px wide" in res.stderr


def test_plan_reads_a_run_config_and_refuses_other_kinds(tmp_path):
    res = runner.invoke(_app(), ["references", "plan", str(REPO / "configs" / "quickstart.yaml"), "--items", "1",
                                 "--threshold", "0.1", "--max-spp", "256", "--probe-resolution", "8"])
    assert res.exit_code == 0, res.output
    out = json.loads(res.stdout.strip().splitlines()[-1])
    assert out["items"][0]["split"] == "train" and out["items"][0]["samples"] == out["items"][0]["spp"] * 64 * 64
    bad = tmp_path / "report.yaml"
    bad.write_text("kind: nonsense\n")
    assert runner.invoke(_app(), ["references", "plan", str(bad)]).exit_code == 2
