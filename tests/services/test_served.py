"""What `mcdp server` and the workers check in a served config (no server needed)."""
from services.served import config_problems


def test_a_valid_config_of_any_view_passes():
    assert config_problems({"config": {"training": {"steps": 3}, "name": "x"}}) == []
    assert config_problems({"config": {"dataset": {"space": "kitchen", "train_count": 1}}}) == []
    assert config_problems({"store_path": "x"}) == []  # no config: nothing to check
    assert config_problems({"config": {"dataset": {"space": "kitchen"}, "kind": "run_config"}}) == []  # full-pipeline


def test_cross_field_rules_are_named():
    problems = config_problems({"config": {"training": {"finetune_loss": "mse"}}})
    assert problems == ["config: training: Value error, set finetune_loss and finetune_steps > 0 together (or "
                        "neither)"]
    (line,) = config_problems({"config": {"dataset": {"space": "kitchen", "train_count": 0, "validation_count": 0,
                                                      "test_count": 0}}})
    assert line.startswith("config: dataset.spaces.0: ") and "at least one item" in line
    (line,) = config_problems({"config": {"dataset": {"space": "kitchen"}, "trainig": {}}})
    assert line.startswith("config: trainig: unknown key")


def test_json_kinds_are_read_and_values_the_server_fills_in_later_are_left_to_the_flow():
    json_kind = {"__prefect_kind": "json", "value": '{"finetune_loss": "mse"}'}
    assert "finetune_loss and finetune_steps" in config_problems({"config": {"training": json_kind}})[0]
    jinja = {"__prefect_kind": "jinja", "template": "{{ flow_run.name }}"}
    assert config_problems({"config": {"training": {"finetune_loss": "mse"}, "name": jinja}}) == []
