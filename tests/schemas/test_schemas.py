import json

import pytest

from schemas.export import JSON_DIR, render_schemas
from schemas.io import SpecError, load, parse
from schemas.run import RunConfig
from schemas.spec import PerturbationSpace
from tests.conftest import REPO

SPACE = {"kind": "perturbation_space", "scene": "living_room", "hotspots": [[0, 1, 0]],
         "camera_boxes": [{"min": [0, 1, 0], "max": [1, 2, 1]}]}


def test_exported_json_schemas_match_models():
    for fname, text in render_schemas().items():
        path = JSON_DIR / fname
        assert path.is_file(), f"{path} missing: run `make schemas`"
        assert path.read_text() == text, f"{path} drifted from the models: run `make schemas`"


def test_quickstart_loads_from_yaml():
    cfg = load(REPO / "configs" / "quickstart.yaml")
    assert isinstance(cfg, RunConfig)
    assert isinstance(cfg.dataset.space, PerturbationSpace)


def test_json_and_yaml_specs_load_the_same(tmp_path):
    (tmp_path / "s.json").write_text(json.dumps(SPACE))
    (tmp_path / "s.yaml").write_text("kind: perturbation_space\nscene: living_room\nhotspots: [[0, 1, 0]]\n"
                                     "camera_boxes:\n  - {min: [0, 1, 0], max: [1, 2, 1]}\n")
    assert load(tmp_path / "s.json") == load(tmp_path / "s.yaml")


@pytest.mark.parametrize("patch, field", [
    ({"hotspots": []}, "hotspots"),
    ({"camera_boxes": [{"min": [0, 2, 0], "max": [1, 1, 1]}]}, "camera_boxes.0"),
    ({"fov_deg": {"min": 10, "max": 200}}, "fov_deg"),
    ({"fov_dg": {"min": 10, "max": 20}}, "fov_dg"),
    ({"count": 0}, "count"),
    ({"materials": {"floor": {"choices": [{"family": "plastic"}]}}}, "materials.floor.choices.0"),
    ({"materials": {"floor": {"choices": [{"family": "diffuse", "weight": -1}]}}}, "weight"),
])
def test_invalid_space_names_the_field(patch, field):
    with pytest.raises(SpecError) as exc:
        parse({**SPACE, **patch}, "spec.yaml")
    assert field in str(exc.value)
    assert "spec.yaml" in str(exc.value)


def test_unknown_kind_is_refused():
    with pytest.raises(SpecError, match="kind: must be one of"):
        parse({"kind": "nope"}, "x.yaml")
