"""Scenes a spec sent to a server may name (built-in, shipped configs/, --scene-root), as
`mcdp validate --served` and the workers' admission check see them."""
import json
import subprocess
import sys
from pathlib import Path

from schemas.io import load
from services.scene_roots import scene_problems
from services.worker import admission_problems
from tests.conftest import REPO, tiny_config

MCDP = str(Path(sys.executable).with_name("mcdp"))
KITCHEN = REPO / "configs" / "perturbations" / "kitchen.yaml"


def _space(tmp_path, **update):
    return load(KITCHEN).model_copy(update=update)


def test_built_in_and_shipped_scenes_are_always_allowed():
    assert scene_problems(load(REPO / "configs" / "quickstart.yaml"), []) == []
    assert scene_problems(load(KITCHEN), []) == []


def test_files_outside_the_roots_are_refused_naming_the_field_and_the_roots(tmp_path):
    roots = [tmp_path / "scenes"]
    inside = _space(tmp_path, scene=str(tmp_path / "scenes" / "a" / "room.usda"))
    assert scene_problems(inside, roots) == []
    (problem,) = scene_problems(_space(tmp_path, scene="/etc/room.usda"), roots)
    assert problem.startswith("scene: '/etc/room.usda' is not allowed on this server")
    assert str(tmp_path / "scenes") in problem and "kitchen" in problem
    escaping = _space(tmp_path, scene=str(tmp_path / "scenes" / ".." / "room.usda"))
    assert len(scene_problems(escaping, roots)) == 1
    wide_root = _space(tmp_path, scene="room.usda", scene_root="/")
    assert [p.split(":")[0] for p in scene_problems(wide_root, roots)] == ["scene", "scene_root"]
    relative = _space(tmp_path, scene="a/room.usda")
    assert scene_problems(relative, roots, base=tmp_path / "scenes") == []


def test_space_files_of_a_run_config_must_lie_under_a_root_too(tmp_path):
    cfg = tiny_config(tmp_path / "work")
    cfg.dataset.spaces[0].space = "/etc/space.yaml"
    (problem,) = scene_problems(cfg, [tmp_path])
    assert problem.startswith("dataset.spaces.0.space: space file /etc/space.yaml is not allowed")
    space_file = tmp_path / "space.json"
    space_file.write_text(_space(tmp_path, scene="/etc/room.usda").model_dump_json())
    cfg.dataset.spaces[0].space = str(space_file)
    (problem,) = scene_problems(cfg, [tmp_path])
    assert problem.startswith(f"dataset.spaces.0.space ({space_file}): scene: '/etc/room.usda'")
    cfg.evaluation.held_out_spaces = ["/etc/held_out.yaml"]
    assert scene_problems(cfg, [tmp_path])[-1].startswith("evaluation.held_out_spaces.0: space file")


def test_the_worker_refuses_invalid_configs_and_foreign_scenes_before_starting(tmp_path):
    cfg = tiny_config(tmp_path / "work").model_dump(mode="json")
    assert admission_problems({"config": cfg}, [], tmp_path) == []
    assert admission_problems({"model_path": "m.pt"}, [], tmp_path) == []
    cfg["training"]["finetune_loss"] = "mse"  # without finetune_steps: only the model validator sees it
    (problem,) = admission_problems({"config": cfg}, [], tmp_path)
    assert problem.startswith("config: training: ") and "finetune_loss and finetune_steps" in problem
    cfg["training"]["finetune_loss"] = None
    cfg["dataset"]["spaces"][0]["space"]["scene"] = "/srv/other/room.usda"
    (problem,) = admission_problems({"config": cfg}, [tmp_path], tmp_path)
    assert problem.startswith("config.dataset.spaces.0.space.scene: '/srv/other/room.usda' is not allowed")


def test_validate_served_exits_2_listing_the_allowed_roots(tmp_path):
    spec = tmp_path / "space.json"
    spec.write_text(_space(tmp_path, scene=str(tmp_path / "elsewhere" / "room.usda")).model_dump_json())
    (tmp_path / "elsewhere").mkdir()
    (tmp_path / "elsewhere" / "room.usda").write_text("#usda 1.0\n")
    local = subprocess.run([MCDP, "validate", str(spec)], capture_output=True, text=True, cwd=REPO)
    assert local.returncode == 0, local.stderr  # local runs keep any path that holds a scene
    res = subprocess.run([MCDP, "validate", str(spec), "--scene-root", str(tmp_path / "scenes")],
                         capture_output=True, text=True, cwd=REPO)
    assert res.returncode == 2
    assert "is not allowed on this server" in res.stderr and str(tmp_path / "scenes") in res.stderr
    res = subprocess.run([MCDP, "validate", str(spec), "--scene-root", str(tmp_path)], capture_output=True, text=True,
                         cwd=REPO)
    assert res.returncode == 0 and json.loads(res.stdout.splitlines()[-1])["valid"] is True
