"""`mcdp scene inspect` (bounds, cameras, lights, slots, variant sets, --variant) and
`mcdp validate --deep` (the space's scene opened: slots exist, hotspots and camera boxes near
its bounds), on a stage authored here."""
from __future__ import annotations

import json

import pytest
import yaml
from pxr import UsdGeom
from typer.testing import CliRunner

from services.cli import app
from tests.scenes.stage_builders import add_material, bind, look_at_camera, new_stage, unit_quad

runner = CliRunner()


@pytest.fixture
def teapot(tmp_path):
    """teapot.usda (centimetres, Z up): a 'shape' variant set (small / tall quads), a camera."""
    stage = new_stage(up_axis="Z", meters_per_unit=0.01, path=str(tmp_path / "teapot.usda"))
    pot = UsdGeom.Xform.Define(stage, "/World/Teapot").GetPrim()
    sets = pot.GetVariantSets().AddVariantSet("shape")
    for name, size in (("small", 10.0), ("tall", 50.0)):
        sets.AddVariant(name)
        sets.SetVariantSelection(name)
        with sets.GetVariantEditContext():
            quad = unit_quad(stage, "/World/Teapot/Body")
            quad.AddScaleOp().Set((size, size, 1.0))
    sets.SetVariantSelection("small")
    bind(stage.GetPrimAtPath("/World/Teapot/Body"), add_material(stage, "glaze"))
    look_at_camera(stage, "/World/Cam", (0, 0, 300), (0, 0, 0))
    stage.Save()
    return tmp_path / "teapot.usda"


def last_json(output: str) -> dict:
    return json.loads(output.strip().splitlines()[-1])


def test_inspect_reports_bounds_in_metres_and_selects_variants(teapot):
    res = runner.invoke(app, ["scene", "inspect", str(teapot)])
    assert res.exit_code == 0, res.output
    report = last_json(res.stdout)
    assert report["bounds_m"]["size"] == pytest.approx([0.2, 0.0, 0.2])  # 10 cm half-size quad, Z up -> Y up
    assert report["variant_sets"]["/World/Teapot"]["shape"] == {"choices": ["small", "tall"], "selected": "small"}
    assert report["cameras"] == ["/World/Cam"] and list(report["slots"]) == ["glaze"]
    assert report["lights"] == {"/default_sky": "environment"}
    tall = last_json(runner.invoke(app, ["scene", "inspect", str(teapot), "--variant", "shape=tall"]).stdout)
    assert tall["bounds_m"]["size"] == pytest.approx([1.0, 0.0, 1.0])
    assert tall["stage"]["variants"]["/World/Teapot"] == {"shape": "tall"}
    bad = runner.invoke(app, ["scene", "inspect", str(teapot), "--variant", "colour=red"])
    assert bad.exit_code == 2 and "no prim has a variant set 'colour'" in bad.output


@pytest.mark.parametrize("change, message", [
    ({}, None),
    ({"hotspots": [[0, 100, 0]]}, "hotspots.0: [0, 100, 0] lies outside the scene bounds"),
    ({"camera_boxes": [{"min": [0, 0, 500], "max": [0, 0, 500]}]}, "camera_boxes.0: "),
    ({"materials": {"enamel": {"choices": [{"family": "diffuse"}]}}}, "materials.enamel: unknown material slot"),
])
def test_validate_deep_opens_the_scene(teapot, change, message):
    space = {"kind": "perturbation_space", "scene": teapot.name, "hotspots": [[0, 0, 0]],
             "camera_boxes": [{"min": [0, 0.5, 1], "max": [0.2, 0.6, 1.2]}], **change}
    path = teapot.parent / "space.yaml"
    path.write_text(yaml.safe_dump(space))
    assert runner.invoke(app, ["validate", str(path)]).exit_code == 0  # the schema alone cannot tell
    res = runner.invoke(app, ["validate", str(path), "--deep"])
    if message is None:
        assert res.exit_code == 0, res.output
    else:
        assert res.exit_code == 2 and message in " ".join(res.output.split()), res.output
