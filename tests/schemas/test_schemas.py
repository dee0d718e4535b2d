import copy
import json
import re

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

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
    assert isinstance(cfg.dataset.spaces[0].space, PerturbationSpace)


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
    ({"seed": -1}, "seed"),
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


# -- malformed specs, generated ---------------------------------------------------------------
FULL_SPACE = {
    "kind": "perturbation_space", "scene": "living_room", "hotspots": [[0, 1, 0], [1, 1, 1]],
    "camera_boxes": [{"min": [0, 1, 0], "max": [1, 2, 1]}, {"min": [-1, 1, -1], "max": [0, 2, 0], "weight": 2}],
    "box_choice": "weight", "fov_deg": {"min": 40, "max": 60}, "roll_deg": {"min": -5, "max": 5},
    "up": [0, 1, 0],
    "materials": {"floor": {"choices": [{"family": "parquet"}, {"family": "diffuse", "weight": 0.5}]},
                  "sofa": {"choices": [{"family": "fabric", "color_min": [0.1, 0.1, 0.1]}]}},
    "environment": {"choices": [{"family": "sky"}], "rotation_deg": {"min": 0, "max": 90}},
    "transforms": {"/World/Table": {"rotate_deg": {"min": -10, "max": 10}}},
    "lights": {"/World/CeilingLight": {"intensity_scale": {"min": 0.5, "max": 2}}},
    "stage": {"variants": {"/World/Chair": {"look": "red"}}, "camera": "/World/Camera"},
    "pruning": {"max_attempts": 4, "max_flat_fraction": 0.9}, "seed": 2,
}
NUMBER_PATHS = ["fov_deg.min", "roll_deg.max", "pruning.preview_size", "seed", "camera_boxes.1.weight",
                "materials.floor.choices.1.weight", "environment.rotation_deg.max",
                "transforms./World/Table.rotate_deg.min", "lights./World/CeilingLight.intensity_scale.max",
                "pruning.max_attempts", "pruning.max_flat_fraction", "hotspots.0.1", "up.2"]
WEIGHT_PATHS = ["camera_boxes.0.weight", "materials.floor.choices.0.weight", "environment.choices.0.weight"]
FAMILIES = ("diffuse", "metal", "wood", "parquet", "tiles", "fabric", "glass")


def _set(doc: dict, path: str, value) -> None:
    keys = path.split(".")
    if keys[0] in ("transforms", "lights"):  # prim-path keys contain dots' neighbours only
        keys = [keys[0], keys[1]] + keys[2:]
    node = doc
    for k in keys[:-1]:
        node = node[int(k)] if isinstance(node, list) else node[k]
    if isinstance(node, list):
        node[int(keys[-1])] = value
    else:
        node[keys[-1]] = value


@st.composite
def malformed(draw):
    """(a spec document broken in one way, a field path its error must name)."""
    doc = copy.deepcopy(FULL_SPACE)
    kind = draw(st.sampled_from(["type", "empty_hotspots", "inverted_box", "fov", "family", "weight",
                                 "unknown_key", "vector_length", "color", "prim_key", "scale", "fraction"]))
    if kind == "type":
        path = draw(st.sampled_from(NUMBER_PATHS))
        bad = draw(st.one_of(st.text(min_size=1).filter(lambda s: not _numeric(s)),
                             st.lists(st.integers(), min_size=2, max_size=3), st.just({"x": 1})))
        _set(doc, path, bad)
        return doc, _parts(path)
    if kind == "empty_hotspots":
        doc["hotspots"] = []
        return doc, "hotspots"
    if kind == "inverted_box":
        i, axis = draw(st.integers(0, 1)), draw(st.integers(0, 2))
        lo = doc["camera_boxes"][i]["min"][axis]
        doc["camera_boxes"][i]["max"][axis] = lo - draw(st.floats(0.001, 100))
        return doc, f"camera_boxes.{i}"
    if kind == "fov":
        which = draw(st.sampled_from(["min", "max"]))
        value = draw(st.floats(-360, 0)) if which == "min" else draw(st.floats(180, 720))
        doc["fov_deg"] = {"min": value, "max": 60} if which == "min" else {"min": 40, "max": value}
        return doc, "fov_deg"
    if kind == "family":
        name = draw(st.text(min_size=1, max_size=12).filter(lambda s: s not in FAMILIES))
        doc["materials"]["floor"]["choices"][0] = {"family": name}
        return doc, "materials.floor.choices.0"
    if kind == "weight":
        path = draw(st.sampled_from(WEIGHT_PATHS))
        _set(doc, path, draw(st.floats(-1e6, 0)))
        return doc, _parts(path)
    if kind == "unknown_key":
        key = draw(st.text(alphabet="abcdefghijklmnopqrstuvwxyz_", min_size=3, max_size=12)
                   .filter(lambda s: s not in FULL_SPACE and s not in schema_fields()))
        doc[key] = 1
        return doc, key
    if kind == "vector_length":
        path = draw(st.sampled_from(["up", "hotspots.1", "camera_boxes.0.min"]))
        _set(doc, path, [1.0] * draw(st.sampled_from([0, 1, 2, 4, 5])))
        return doc, path
    if kind == "color":
        doc["materials"]["sofa"]["choices"][0]["color_min"] = [0.1, draw(st.floats(1.0001, 10)), 0.1]
        return doc, "materials.sofa.choices.0"
    if kind == "prim_key":
        name = draw(st.text(alphabet="abcXYZ_ ", min_size=1, max_size=8))
        section = draw(st.sampled_from(["transforms", "lights"]))
        doc[section] = {name: {}}
        return doc, section
    if kind == "scale":
        doc["lights"]["/World/CeilingLight"]["intensity_scale"] = {"min": draw(st.floats(-100, -1e-3)), "max": 1}
        return doc, "lights./World/CeilingLight.intensity_scale"
    doc["pruning"]["max_blown_fraction"] = draw(st.floats(1.0001, 50))
    return doc, "pruning.max_blown_fraction"


def _parts(path: str) -> str | tuple[str, ...]:
    """The substrings an error at ``path`` shows: a union member's tag follows ``choices.<i>``."""
    match = re.match(r"(.*choices\.\d+)\.(.*)", path)
    return (match.group(1), match.group(2)) if match else path


def _numeric(s: str) -> bool:
    try:
        float(s)
    except ValueError:
        return False
    return True


def schema_fields() -> set[str]:
    return set(PerturbationSpace.model_fields)


def test_full_space_is_valid():
    assert parse(copy.deepcopy(FULL_SPACE), "spec.yaml").environment.choices[0].family == "sky"


@settings(max_examples=400, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(malformed())
def test_any_malformed_space_is_refused_naming_the_field(case):
    doc, field = case
    with pytest.raises(SpecError) as exc:
        parse(doc, "spec.yaml")
    assert all(part in str(exc.value) for part in ((field,) if isinstance(field, str) else field))
    assert "spec.yaml" in str(exc.value)


@pytest.fixture(scope="module")
def small_scene():
    from pxr import Gf, UsdLux

    from pipeline.scenes.usd import convert_stage
    from tests.scenes.stage_builders import add_material, bind, new_stage, unit_quad

    stage = new_stage()
    bind(unit_quad(stage, "/World/Table"), add_material(stage, "floor"))
    light = UsdLux.SphereLight.Define(stage, "/World/Lamp")
    light.AddTranslateOp().Set(Gf.Vec3d(0, 1, 0))
    return convert_stage(stage)


@settings(max_examples=100, deadline=None)
@given(section=st.sampled_from(["materials", "transforms", "lights"]),
       name=st.text(alphabet="abcdefghijklmnopqrstuvwxyzABC_", min_size=1, max_size=10))
def test_unknown_slot_prim_or_light_is_refused_naming_it(small_scene, section, name):
    from pipeline.scenes import SceneError
    from pipeline.scenes.check import check_space

    key = name if section == "materials" else f"/World/{name}"
    if key in ("floor", "/World/Table", "/World/Lamp") or (section == "lights" and key == "/World/Table"):
        return
    value = {"choices": [{"family": "metal"}]} if section == "materials" else {}
    space = PerturbationSpace.model_validate({**SPACE, section: {key: value}})
    with pytest.raises(SceneError, match=rf"^{section}\.{key}: "):
        check_space(space, small_scene)
    check_space(PerturbationSpace.model_validate({**SPACE, "materials": {"floor": value if section == "materials"
                                                                          else {"choices": [{"family": "metal"}]}},
                                                  "transforms": {"/World/Table": {}},
                                                  "lights": {"/World/Lamp": {}}}), small_scene)
