"""Flow-run parameters built by `mcdp submit` (no server needed)."""
from pathlib import Path

import pytest

from schemas.io import SpecError, load
from services.deployments import DEPLOYMENTS, lookup
from services.served import config_view
from services.submit import as_run_config, parameters

REPO = Path(__file__).resolve().parents[2]
QUICKSTART = REPO / "configs" / "quickstart.yaml"


def test_a_perturbation_space_becomes_a_default_run_named_after_its_file_and_its_scene():
    path = REPO / "configs" / "perturbations" / "kitchen.yaml"
    cfg = as_run_config(load(path), path)
    assert cfg.name == "kitchen" and cfg.dataset.spaces[0].space.scene == load(path).scene
    params = parameters(cfg, [], lookup("generate-dataset"), str(path))
    assert params["config"]["dataset"] == {"space": "kitchen"}  # the shipped space by name, the one-space shorthand


def test_an_edited_or_own_space_travels_inline():
    params = parameters(load(QUICKSTART), ["config.dataset.spaces.0.space.seed=7"], lookup("generate-dataset"),
                        str(QUICKSTART))
    space = params["config"]["dataset"]["space"]
    assert space["scene"] == "living_room" and space["seed"] == 7


def test_each_deployment_gets_the_sections_its_flow_uses():
    cfg = load(QUICKSTART)
    sections = {name: set(parameters(cfg, [], spec, str(QUICKSTART)).get("config", {})) - {"name", "work_dir", "kind"}
                for name, spec in DEPLOYMENTS.items()}
    assert sections == {"generate-dataset": {"dataset"}, "render-references": {"dataset"},
                        "extract-patches": {"patches"}, "train": {"training"},
                        "scheduled-training": {"patches", "training"}, "evaluate": {"evaluation", "training"},
                        "nightly-evaluation": {"dataset", "evaluation", "training"}, "denoise-store": set(),
                        "full-pipeline": {"dataset", "training", "evaluation", "patches"}}


def test_config_fields_and_flow_parameters_are_typed_and_checked():
    cfg = load(QUICKSTART)
    params = parameters(cfg, ["config.dataset.render.width=48", "store_path=/tmp/x.zarr"], lookup("generate-dataset"),
                        str(QUICKSTART))
    assert params["config"]["dataset"]["render"]["width"] == 48 and params["store_path"] == "/tmp/x.zarr"
    with pytest.raises(SpecError, match="training.steps"):
        parameters(cfg, ["config.training.steps=-1"], lookup("train"), str(QUICKSTART))
    with pytest.raises(SpecError, match="--param bogus"):
        parameters(cfg, ["bogus=1"], lookup("train"), str(QUICKSTART))


def test_method_patterns_matching_nothing_are_refused_before_the_run_is_created():
    cfg = load(QUICKSTART)
    bad = ['config.evaluation.methods=["oidn-*", "nfr"]']
    for name in ("evaluate", "nightly-evaluation", "full-pipeline"):
        with pytest.raises(SpecError, match="evaluation.methods.*nfr"):
            parameters(cfg, bad, lookup(name), str(QUICKSTART))
    assert parameters(cfg, bad, lookup("generate-dataset"), str(QUICKSTART))  # a flow that never evaluates
    assert parameters(cfg, ['config.evaluation.methods=["oidn-*", "nfor"]'], lookup("evaluate"), str(QUICKSTART))


def test_denoise_store_gets_its_own_parameters_and_the_run_they_default_to():
    params = parameters(load(QUICKSTART), ["model_path=m.pt", "store_path=s.zarr", "spps=[2, 4]"],
                        lookup("denoise-store"), str(QUICKSTART))
    assert params == {"model_path": "m.pt", "store_path": "s.zarr", "spps": [2, 4],
                      "config": {"name": "quickstart", "work_dir": str(REPO / "runs")}}


def test_a_dataset_of_several_spaces_keeps_its_list():
    path = REPO / "configs" / "library.yaml"
    dataset = parameters(load(path), [], lookup("generate-dataset"), str(path))["config"]["dataset"]
    assert [e["space"] for e in dataset["spaces"]] == ["living_room", "bathroom", "kitchen", "courtyard",
                                                       "glass_still_life", "reading_room"]
    assert "space" not in dataset


def test_list_items_are_addressed_by_index():
    params = parameters(load(QUICKSTART), ["config.dataset.spaces.0.train_count=9"], lookup("generate-dataset"),
                        str(QUICKSTART))
    assert params["config"]["dataset"]["train_count"] == 9
    with pytest.raises(SpecError, match="3 is not an index"):
        parameters(load(QUICKSTART), ["config.dataset.spaces.3.train_count=9"], lookup("generate-dataset"),
                   str(QUICKSTART))


@pytest.mark.parametrize("config", ["quickstart.yaml", "library.yaml"])
def test_served_parameters_carry_only_what_the_config_sets(config):
    """A flow validates its parameters into its view: defaults the user never set must not arrive
    as set values (a fine-tuning run would take them for architecture it asked for)."""
    from pipeline.train.warm_start import warm_start

    path = REPO / "configs" / config
    cfg = load(path)
    for name in ("train", "full-pipeline", "scheduled-training", "evaluate"):
        served = config_view(lookup(name).flow()).model_validate(parameters(cfg, [], lookup(name), str(path))["config"])
        assert served.training == cfg.training
        assert served.training.model_fields_set == cfg.training.model_fields_set
    if cfg.training.init_from is not None:  # the quickstart fine-tunes OIDN's network
        assert warm_start(served.training).cfg.oidn_network == "rt_hdr_alb_nrm"
