"""Non-finite, degenerate and unaffordable values are refused by `mcdp validate` with exit 2 and
a one-line message naming the field (printed as it is, markup characters included)."""
import json
import re

import pytest
from typer.testing import CliRunner

from services.cli import app
from tests.conftest import REPO

SPACE = {"kind": "perturbation_space", "scene": "living_room", "hotspots": [[0, 1, 0]],
         "camera_boxes": [{"min": [0, 1, 0], "max": [1, 2, 1]}]}
runner = CliRunner()


def _validate(tmp_path, text: str, name: str = "spec.yaml"):
    (tmp_path / name).write_text(text)
    return runner.invoke(app, ["validate", str(tmp_path / name)])


def _space_yaml(**patch) -> str:
    return json.dumps({**SPACE, **patch}).replace('"NaN"', ".nan").replace('"Inf"', ".inf").replace('"-Inf"', "-.inf")


@pytest.mark.parametrize("patch, field", [
    ({"hotspots": [["NaN", 1, 0]]}, "hotspots.0.0"),
    ({"up": [0, "Inf", 0]}, "up.1"),
    ({"up": ["NaN", "NaN", "NaN"]}, "up.0"),
    ({"fov_deg": {"min": "NaN", "max": 50}}, "fov_deg.min"),
    ({"roll_deg": {"min": "-Inf", "max": 0}}, "roll_deg.min"),
    ({"camera_boxes": [{"min": [0, 1, 0], "max": [1, "Inf", 1]}]}, "camera_boxes.0.max.1"),
    ({"environment": {"intensity": {"min": 1, "max": "Inf"}}}, "environment.intensity.max"),
    ({"pruning": {"min_distance_m": "NaN"}}, "pruning.min_distance_m"),
])
def test_non_finite_space_values_exit_2_naming_the_field(tmp_path, patch, field):
    # YAML's .nan/.inf: JSON is YAML, and the replaced strings become YAML's non-finite floats
    res = _validate(tmp_path, _space_yaml(**patch))
    assert res.exit_code == 2, res.output
    assert f"{field}: Input should be a finite number" in res.output


@pytest.mark.parametrize("key, value", [("learning_rate", ".inf"), ("time_budget_s", ".nan")])
def test_non_finite_training_values_exit_2(tmp_path, key, value):
    text = re.sub(rf"(?m)^  {key}: .*\n", "", (REPO / "configs" / "quickstart.yaml").read_text())
    text = re.sub(r"(?m)^training:.*\n", f"training:\n  {key}: {value}\n", text, count=1)
    text = text.replace("perturbations/", str(REPO / "configs" / "perturbations") + "/")
    text = text.replace("../models/", str(REPO / "models") + "/")
    res = _validate(tmp_path, text)
    assert res.exit_code == 2, res.output
    assert f"training.{key}: Input should be a finite number" in res.output


@pytest.mark.parametrize("patch, message", [
    ({"camera_boxes": [{"min": [0, 1, 0], "max": [0, 1, 0]}]}, "every camera of camera_boxes.0 is within"),
    ({"camera_boxes": [{"min": [0, 3, 0], "max": [0, 5, 0]}]}, "sees hotspots.0 straight along up"),
])
def test_degenerate_views_exit_2(tmp_path, patch, message):
    res = _validate(tmp_path, _space_yaml(**patch))
    assert res.exit_code == 2 and message in res.output, res.output
    ok = _validate(tmp_path, _space_yaml(**patch, up=[1, 0, 0] if "along" in message else [0, 1, 0],
                                         hotspots=[[0, 1, 0]] if "along" in message else [[2, 1, 0]]))
    assert ok.exit_code == 0, ok.output


@pytest.mark.parametrize("render, field, cost", [
    ({"reference_spp": 10**15}, "dataset.render.reference_spp", "h on 2 CPU cores"),
    ({"spp_ladder": [1, 2, 10**6]}, "dataset.render.spp_ladder", "maximum 65536"),
    ({"reference": {"max_spp": 10**9}}, "dataset.render.reference.max_spp", "h on 2 CPU cores"),
    ({"width": 8192, "height": 8192, "reference_spp": 2**20}, "dataset.render", "samples, about"),
])
def test_unaffordable_render_settings_exit_2_with_their_cost(tmp_path, render, field, cost):
    doc = {"kind": "run_config", "dataset": {"space": SPACE, "render": render}}
    res = _validate(tmp_path, json.dumps(doc), "run.json")
    assert res.exit_code == 2, res.output
    assert field in res.output and cost in res.output


def test_messages_with_markup_characters_are_printed_as_they_are(tmp_path):
    res = _validate(tmp_path, _space_yaml(box_choice="[/][bold]x[/bold]"))
    assert res.exit_code == 2, res.output
    assert "box_choice" in res.output and "[/][bold]x[/bold]" in res.output
    (tmp_path / "[red]odd[" / "]").mkdir(parents=True)
    res = _validate(tmp_path, _space_yaml(), "[red]odd[/]/spec.yaml")
    assert res.exit_code == 0 and "[red]odd[/]/spec.yaml is a valid" in res.output, res.output
    res = _validate(tmp_path, _space_yaml(kind={"nested": "[/]"}))
    assert res.exit_code == 2 and "kind: must be one of" in res.output


@pytest.mark.parametrize("name", ["..", ".", ".hidden", "a/b", ""])
def test_run_names_are_safe_directory_names(tmp_path, name):
    doc = {"kind": "run_config", "name": name, "work_dir": str(tmp_path / "work"), "dataset": {"space": SPACE}}
    res = _validate(tmp_path, json.dumps(doc), "run.json")
    assert res.exit_code == 2 and "name: String should match pattern" in res.output, res.output
    assert not (tmp_path / "work").exists() and sorted(p.name for p in tmp_path.iterdir()) == ["run.json"]
