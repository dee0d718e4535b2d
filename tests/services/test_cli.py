"""The `mcdp` CLI as a user runs it (typer's runner, same process)."""
import json

import pytest
import yaml
from typer.testing import CliRunner

from services.cli import app
from tests.conftest import REPO

runner = CliRunner()


def _last_json(out: str) -> dict:
    return json.loads(out.strip().splitlines()[-1])


@pytest.mark.parametrize("cmd", [[], ["validate"], ["run"], ["inspect"], ["export"]])
def test_every_command_has_help(cmd):
    res = runner.invoke(app, [*cmd, "--help"])
    assert res.exit_code == 0
    assert "Usage" in res.output


def test_validate_accepts_shipped_configs():
    for path in ["configs/quickstart.yaml", "configs/perturbations/living_room.yaml"]:
        res = runner.invoke(app, ["validate", str(REPO / path)])
        assert res.exit_code == 0, res.output
        assert _last_json(res.stdout)["valid"] is True


def test_invalid_config_names_the_field_and_writes_nothing(tmp_path):
    cfg = yaml.safe_load((REPO / "configs" / "quickstart.yaml").read_text())
    cfg["work_dir"] = str(tmp_path / "work")
    cfg["dataset"]["space"] = str(REPO / "configs" / "perturbations" / "living_room.yaml")
    cfg["dataset"]["render"]["spp_ladder"] = [4, 2]
    cfg["training"]["kernal_size"] = 5
    bad = tmp_path / "bad.yaml"
    bad.write_text(yaml.safe_dump(cfg))
    for cmd in (["validate", str(bad)], ["run", str(bad)]):
        res = runner.invoke(app, cmd)
        assert res.exit_code == 2
        assert "dataset.render.spp_ladder" in res.output
        assert "training.kernal_size" in res.output and "unknown key" in res.output
    assert not (tmp_path / "work").exists()


def test_inspect_and_export_a_real_store(tiny_store, tmp_path):
    res = runner.invoke(app, ["inspect", tiny_store])
    assert res.exit_code == 0, res.output
    info = _last_json(res.stdout)
    assert info["complete"] == info["planned"] == 5
    assert info["ladder"] == [1, 2, 4, 8]
    res = runner.invoke(app, ["export", tiny_store, "--item", "3", "--out", str(tmp_path / "exr")])
    assert res.exit_code == 0, res.output
    files = _last_json(res.stdout)["files"]
    assert len(files) == 4 + 4 + 4 + 1  # A and B per rung, full per total spp, reference
    from pipeline.export.exr import read_exr

    channels = read_exr(files[0])
    assert channels["color"].shape == (32, 32, 3)


def test_inspect_of_a_missing_store_fails_clearly(tmp_path):
    res = runner.invoke(app, ["inspect", str(tmp_path / "nope.zarr")])
    assert res.exit_code == 2
    assert "no dataset store" in res.output


def test_serve_schedules_on_needs_a_config():
    res = runner.invoke(app, ["serve", "--schedules", "on", "--no-work"])
    assert res.exit_code == 2 and "--schedules on" in res.output and "--config" in res.output
    res = runner.invoke(app, ["serve", "--schedules", "maybe"])
    assert res.exit_code == 2 and "neither on nor off" in res.output
