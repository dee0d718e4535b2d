"""The spec loader bounds its input before trusting it, and resolves relative paths against the
config file's directory."""
import json
import time

import pytest

from schemas.io import MAX_SPEC_BYTES, SpecError, load, load_document, parse, repo_path
from tests.conftest import REPO

SPACE_YAML = ("kind: perturbation_space\nscene: living_room\nhotspots: [[0, 1, 0]]\n"
              "camera_boxes:\n  - {min: [0, 1, 0], max: [1, 2, 1]}\n")
BOMB = "kind: perturbation_space\n" + "".join(
    f"l{i}: &l{i} [{', '.join([f'*l{i - 1}' if i else '1'] * 9)}]\n" for i in range(12))


def test_an_alias_bomb_is_refused_at_once(tmp_path):
    (tmp_path / "bomb.yaml").write_text(BOMB)
    assert len(BOMB) < 2000
    start = time.perf_counter()
    with pytest.raises(SpecError, match=r"bomb\.yaml: not valid YAML: .*alias \*l0 is not allowed"):
        load(tmp_path / "bomb.yaml")
    assert time.perf_counter() - start < 1.0


@pytest.mark.parametrize("name, text, message", [
    ("dup.yaml", SPACE_YAML + "scene: kitchen\n", r"duplicate key 'scene'"),
    ("dup.json", '{"kind": "perturbation_space", "kind": "run_config"}', r"duplicate key 'kind'"),
    ("deep.yaml", "kind: " + "[" * 5000 + "]" * 5000 + "\n", r"nested too deeply|not valid YAML"),
    ("deep.json", '{"kind": ' + "[" * 100000 + "]" * 100000 + "}", r"nested too deeply|not valid JSON"),
    ("big.json", '{"kind": "' + "x" * 99 + '", "digits": ' + "9" * 5000 + "}", r"not valid JSON"),
    ("list.yaml", "- 1\n- 2\n", r"top level must be a mapping"),
])
def test_malformed_documents_are_refused_naming_the_problem(tmp_path, name, text, message):
    (tmp_path / name).write_text(text)
    with pytest.raises(SpecError, match=message):
        load_document(tmp_path / name)


def test_binary_and_oversized_files_are_refused_before_parsing(tmp_path):
    (tmp_path / "blob.yaml").write_bytes(bytes(range(256)) * 4)
    with pytest.raises(SpecError, match="not a text file"):
        load_document(tmp_path / "blob.yaml")
    (tmp_path / "nul.yaml").write_bytes(b"kind: perturbation_space\n\x00\n")
    with pytest.raises(SpecError, match="NUL"):
        load_document(tmp_path / "nul.yaml")
    (tmp_path / "huge.yaml").write_text(SPACE_YAML + "# " + "x" * MAX_SPEC_BYTES + "\n")
    start = time.perf_counter()
    with pytest.raises(SpecError, match=f"more than a spec may have \\({MAX_SPEC_BYTES}\\)"):
        load_document(tmp_path / "huge.yaml")
    assert time.perf_counter() - start < 0.5


@pytest.mark.parametrize("kind", [{"a": 1}, ["run_config"], 3, None])
def test_kind_of_any_type_is_an_error_naming_kind(kind):
    with pytest.raises(SpecError, match=r"x\.yaml: kind: must be one of"):
        parse({"kind": kind}, "x.yaml")


def test_work_dir_and_spaces_resolve_against_the_config_file(tmp_path, monkeypatch):
    (tmp_path / "spaces").mkdir()
    (tmp_path / "spaces" / "room.yaml").write_text(SPACE_YAML)
    (tmp_path / "configs").mkdir()
    cfg = {"kind": "run_config", "work_dir": "../out", "dataset": {"space": "../spaces/room.yaml"}}
    (tmp_path / "configs" / "run.json").write_text(json.dumps(cfg))
    monkeypatch.chdir(REPO)
    loaded = load(tmp_path / "configs" / "run.json")
    assert loaded.work_dir == str(tmp_path / "out")
    assert loaded.dataset.spaces[0].space.scene == "living_room"
    cfg["dataset"]["space"] = "room.yaml"
    (tmp_path / "configs" / "run.json").write_text(json.dumps(cfg))
    with pytest.raises(SpecError, match=r"dataset\.spaces\.0\.space: 'room\.yaml' resolves to .*configs/room\.yaml.*"
                                        r"against the config file's directory, .*configs\)"):
        load(tmp_path / "configs" / "run.json")
    assert load(REPO / "configs" / "quickstart.yaml").work_dir == str(REPO / "runs")


def test_input_files_resolve_beside_the_config_and_stay_repository_relative_inside_it(tmp_path, monkeypatch):
    """One rule: relative paths resolve beside the config; the repository's own files (shipped
    models, spaces) are kept repository-relative, so a worker in another checkout or image
    finds its own copy; ``repo_path`` reads either form back."""
    cfg = {"kind": "run_config", "dataset": {"space": str(REPO / "configs" / "perturbations" / "bathroom.yaml")},
           "training": {"init_from": "mine.pt"},
           "evaluation": {"models": [{"name": "m", "path": "../models/library-full.pt"}],
                          "held_out_spaces": ["perturbations/kitchen.yaml"]}}
    (tmp_path / "run.json").write_text(json.dumps(cfg))
    monkeypatch.chdir(tmp_path.parent)  # the working directory plays no part
    outside = load(tmp_path / "run.json")
    assert outside.training.init_from == str(tmp_path / "mine.pt")
    assert outside.evaluation.held_out_spaces == [str(tmp_path / "perturbations" / "kitchen.yaml")]
    quick = load(REPO / "configs" / "quickstart.yaml")
    assert quick.training.init_from == "oidn:rt_hdr_alb_nrm"  # OIDN's network: a name, not a path
    assert repo_path(outside.training.init_from) == tmp_path / "mine.pt"
    repo = tmp_path.parent  # a repository holding the config's folder
    monkeypatch.setattr("schemas.io.REPO", repo)
    inside = load(tmp_path / "run.json")
    assert inside.training.init_from == f"{tmp_path.name}/mine.pt"
    assert repo_path(inside.training.init_from) == tmp_path / "mine.pt"
    assert inside.evaluation.held_out_spaces == [f"{tmp_path.name}/perturbations/kitchen.yaml"]
    assert inside.evaluation.models[0].path == "models/library-full.pt"
    assert outside.evaluation.models[0].path == str(repo / "models" / "library-full.pt")


def test_a_saved_config_outside_the_repository_keeps_finding_the_repository_files_it_names(tmp_path):
    """What `mcdp serve --config` and a form do: a shipped config fine-tuning a shipped model
    (``models/library-full.pt``, repository-relative once loaded) saved elsewhere loads back naming
    the same shipped model, while a file that does exist beside the saved config still wins."""
    quick = load(REPO / "configs" / "quickstart.yaml")
    quick.training.init_from = "models/library-full.pt"
    saved = tmp_path / "served.json"
    saved.write_text(quick.model_dump_json(exclude_unset=True))
    again = load(saved)
    assert again.training.init_from == "models/library-full.pt"
    assert repo_path(again.training.init_from).is_file()
    (tmp_path / "models").mkdir()
    (tmp_path / "models" / "library-full.pt").write_bytes(b"mine")
    assert load(saved).training.init_from == str(tmp_path / "models" / "library-full.pt")


def test_a_config_extends_another_in_its_folder_section_by_section(tmp_path):
    (tmp_path / "base.yaml").write_text("kind: run_config\nname: lib\nwork_dir: out\ndataset: {space: kitchen}\n"
                                        "training: {steps: 7, learning_rate: 0.01}\n")
    (tmp_path / "tuned.yaml").write_text("extends: base.yaml\ntraining: {steps: 3}\n")
    cfg = load(tmp_path / "tuned.yaml")
    assert cfg.name == "lib" and cfg.work_dir == str(tmp_path / "out")  # the same run: the same store
    assert cfg.training.steps == 3 and cfg.training.learning_rate == 1e-3  # a section is replaced whole
    assert cfg.dataset.spaces[0].space.scene == "kitchen"
    shipped = load(REPO / "configs" / "library-oidn.yaml")
    library = load(REPO / "configs" / "library.yaml")
    assert shipped.model_dump(exclude={"training"}) == library.model_dump(exclude={"training"})
    assert shipped.training.init_from.startswith("oidn:")


@pytest.mark.parametrize("text, message", [
    ("extends: ../base.yaml\n", "name a config file in the same folder"),
    ("extends: missing.yaml\n", "is not a file beside it"),
    ("extends: loop.yaml\n", "extends back to"),
    ("extends: [base.yaml]\n", "name a config file in the same folder"),
])
def test_a_bad_extends_is_refused_naming_the_field(tmp_path, text, message):
    (tmp_path / "loop.yaml").write_text("extends: tuned.yaml\n")
    (tmp_path / "tuned.yaml").write_text(text)
    with pytest.raises(SpecError, match=message) as err:
        load(tmp_path / "tuned.yaml")
    assert "extends" in str(err.value)
