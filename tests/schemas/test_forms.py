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
