"""What the server-side JSON Schema (the Prefect form) offers and enforces by itself."""
from pipeline.scenes.library import BUILTIN_SCENES
from schemas.run import RunConfig
from schemas.spec import PerturbationSpace


def test_the_form_lists_the_built_in_scenes_beside_a_free_path():
    prop = PerturbationSpace.model_json_schema()["properties"]["scene"]
    choices = [s for s in prop["anyOf"] if "enum" in s]
    assert choices and choices[0]["enum"] == list(BUILTIN_SCENES)
    assert any(s.get("type") == "string" and "enum" not in s for s in prop["anyOf"])


def test_the_form_starts_with_the_most_used_fields_and_refuses_even_kernels():
    schema = RunConfig.model_json_schema()
    assert list(schema["properties"])[:4] == ["name", "dataset", "training", "evaluation"]
    training = schema["$defs"]["TrainingConfig"]["properties"]
    assert list(training)[:4] == ["steps", "learning_rate", "batch_size", "init_from"]
    kernel = training["kernel_size"]
    assert 4 not in kernel["enum"] and {3, 5, 21} <= set(kernel["enum"])


def test_each_view_holds_its_sections_first_and_a_run_config_validates_into_it():
    from schemas.io import load
    from schemas.run import DatasetRun, EvaluationRun, RunLocation
    from tests.conftest import REPO

    assert list(DatasetRun.model_fields) == ["dataset", "name", "work_dir"]
    assert list(EvaluationRun.model_fields) == ["evaluation", "training", "name", "work_dir"]
    assert list(RunLocation.model_fields) == ["name", "work_dir"]
    cfg = load(REPO / "configs" / "quickstart.yaml")
    view = DatasetRun.model_validate(cfg)  # attributes read, the other sections dropped
    assert view.dataset is cfg.dataset and not hasattr(view, "training")


def test_the_dataset_form_offers_one_scene_and_its_counts_first():
    from schemas.run import DatasetConfig, DatasetRun

    props = DatasetRun.model_json_schema()["$defs"]["DatasetConfig"]
    assert list(props["properties"]) == ["space", "train_count", "validation_count", "test_count", "render", "spaces"]
    assert "required" not in props  # either form; the model checks which
    assert DatasetConfig.model_validate({"space": "kitchen", "train_count": 2}).spaces[0].train_count == 2


def test_no_form_default_is_a_whole_section_or_an_architecture_field():
    from schemas.run import ARCHITECTURE_FIELDS, TrainingRun

    schema = TrainingRun.model_json_schema()
    assert "default" not in schema["properties"]["training"]
    training = schema["$defs"]["TrainingConfig"]["properties"]
    assert [f for f in ARCHITECTURE_FIELDS if "default" in training[f]] == []
    assert "unset: the checkpoint's when fine-tuning, else 5" in training["kernel_size"]["description"]
    # a choice, not a checkbox: the V1 UI sends an unticked box as false
    assert training["residual"]["enum"] == [True, False] and "type" not in training["residual"]
    assert training["steps"]["default"] == 400  # the others keep theirs
