"""Every way a hard user's input or environment can fail a command ends in one `error:` line and
exit 2, never a traceback: bad scene paths and magnitudes, booleans for counts and refused YAML
through `mcdp validate`, unwritable targets through `mcdp run`, `mcdp export` and the dataset
build, and a scene that reaches outside its root through `python -m pipeline.dataset`."""
import contextlib
import os
import subprocess

import pytest
import yaml
from typer.testing import CliRunner

from pipeline.dataset.__main__ import main as dataset_main
from services.cli import app
from tests.conftest import REPO

runner = CliRunner()
SPACE = yaml.safe_load((REPO / "configs" / "perturbations" / "bathroom.yaml").read_text())
BOMB = "kind: perturbation_space\n" + "".join(
    f"l{i}: &l{i} [{', '.join([f'*l{i - 1}' if i else '1'] * 9)}]\n" for i in range(12))


def _one_line(output: str, *needles: str) -> None:
    lines = [line for line in output.splitlines() if line.strip()]
    assert len(lines) == 1 and lines[0].startswith("error: "), output
    assert all(n in lines[0] for n in needles), output


def _space(tmp_path, **change) -> str:
    path = tmp_path / "space.yaml"
    path.write_text(yaml.safe_dump({**SPACE, **change}))
    return str(path)


@pytest.mark.parametrize("change, needle", [
    ({"scene": "/etc/passwd"}, "neither a built-in scene"),
    ({"scene": "/dev/zero"}, "neither a built-in scene"),
    ({"scene": "../../etc/passwd"}, "neither a built-in scene"),
    ({"scene": "missing.usda"}, "missing.usda not found"),
    ({"scene": "folder.usda"}, "folder.usda is not a regular file"),
    ({"scene": "../outside.usda", "scene_root": "root"}, "outside.usda is outside the scene root"),
    ({"camera_boxes": [{"min": [0, 1, 0], "max": [1e30, 2, 1]}]}, "camera_boxes.0.max.0"),
    ({"lights": {"/World/Bulb0": {"intensity_scale": {"min": 1, "max": 1e300}}}}, "must lie inside [0, 10000]"),
    ({"seed": True}, "seed: True holds a boolean"),
])
def test_validate_refuses_a_bad_space_in_one_line(tmp_path, change, needle):
    (tmp_path / "folder.usda").mkdir()
    (tmp_path / "root").mkdir()
    (tmp_path / "outside.usda").write_text("#usda 1.0\n")
    res = runner.invoke(app, ["validate", _space(tmp_path, **change)])
    assert res.exit_code == 2
    _one_line(res.output, needle)


@pytest.mark.parametrize("text, needle", [
    (BOMB, "alias *l0 is not allowed"),
    ("kind: !!python/object/apply:os.system ['true']\n", "tags that make Python objects are refused"),
    ("kind: run_config\nname: a\nname: b\n", "duplicate key 'name'"),
    ("kind: run_config\nname: a\ndataset: {space: living_room, train_count: true}\n", "train_count: True holds"),
])
def test_validate_refuses_bad_documents_in_one_line(tmp_path, text, needle):
    (tmp_path / "spec.yaml").write_text(text)
    res = runner.invoke(app, ["validate", str(tmp_path / "spec.yaml")])
    assert res.exit_code == 2
    _one_line(res.output, needle)


@contextlib.contextmanager
def _unwritable(folder):
    """``folder`` made unwritable for this user (immutable when root), restored afterwards."""
    folder.mkdir(parents=True, exist_ok=True)
    if os.geteuid() == 0:
        if subprocess.run(["chattr", "+i", str(folder)], capture_output=True).returncode != 0:
            pytest.skip("running as root without chattr: no folder can be made unwritable")
    else:
        folder.chmod(0o555)
    try:
        yield folder
    finally:
        if os.geteuid() == 0:
            subprocess.run(["chattr", "-i", str(folder)], check=True)
        else:
            folder.chmod(0o755)


def test_unwritable_targets_end_in_one_line(tiny_run_config, tiny_store, tmp_path):
    with _unwritable(tmp_path / "locked") as locked:
        res = runner.invoke(app, ["export", tiny_store, "--item", "0", "--out", str(locked / "exr")])
        assert res.exit_code == 2
        _one_line(res.output, f"cannot write or read {locked / 'exr'}")

        cfg = tiny_run_config.model_copy(update={"work_dir": str(locked / "work")})
        (tmp_path / "run.json").write_text(cfg.model_dump_json())
        res = runner.invoke(app, ["run", str(tmp_path / "run.json"), "--until", "dataset"])
        assert res.exit_code == 2
        _one_line(res.output, f"cannot write or read {locked / 'work'}")
        assert dataset_main([str(tmp_path / "run.json"), str(locked / "d.zarr")]) == 2
        assert os.listdir(locked) == []


def test_a_build_whose_scene_reaches_outside_its_root_exits_2_in_one_line(tiny_run_config, tmp_path, capsys):
    (tmp_path / "scenes").mkdir()
    (tmp_path / "secret.usda").write_text('#usda 1.0\ndef "S" {}\n')
    (tmp_path / "scenes" / "room.usda").write_text('#usda 1.0\ndef "R" ( references = @../secret.usda@ ) {}\n')
    space = tiny_run_config.dataset.spaces[0].space.model_copy(update={"scene": str(tmp_path / "scenes" / "room.usda")})
    cfg = tiny_run_config.model_copy(deep=True)
    cfg.dataset.spaces[0].space = space
    (tmp_path / "run.json").write_text(cfg.model_dump_json())
    capsys.readouterr()
    assert dataset_main([str(tmp_path / "run.json"), str(tmp_path / "d.zarr")]) == 2
    _one_line(capsys.readouterr().err, "secret.usda is outside the scene root")
