"""Flow-run parameters built by `mcdp submit` (no server needed)."""
from pathlib import Path

import pytest

from schemas.io import SpecError, load
from services.deployments import lookup
from services.submit import as_run_config, parameters

REPO = Path(__file__).resolve().parents[2]


def test_a_perturbation_space_becomes_a_default_run_named_after_its_file():
    path = REPO / "configs" / "perturbations" / "kitchen.yaml"
    cfg = as_run_config(load(path), path)
    assert cfg.name == "kitchen" and cfg.dataset.spaces[0].space.scene == load(path).scene
    params = parameters(cfg, [], lookup("generate-dataset"), str(path))
    assert params["config"]["dataset"]["spaces"][0]["space"]["scene"] == load(path).scene


def test_config_fields_and_flow_parameters_are_typed_and_checked():
    path = REPO / "configs" / "quickstart.yaml"
    cfg = load(path)
    params = parameters(cfg, ["config.training.steps=7", "store_path=/tmp/x.zarr"], lookup("generate-dataset"),
                        str(path))
    assert params["config"]["training"]["steps"] == 7 and params["store_path"] == "/tmp/x.zarr"
    with pytest.raises(SpecError, match="training.steps"):
        parameters(cfg, ["config.training.steps=-1"], lookup("train"), str(path))
    with pytest.raises(SpecError, match="--param bogus"):
        parameters(cfg, ["bogus=1"], lookup("train"), str(path))


def test_a_flow_without_a_config_gets_only_its_own_parameters():
    path = REPO / "configs" / "quickstart.yaml"
    params = parameters(load(path), ["model_path=m.pt", "store_path=s.zarr", "out_dir=o", "spps=[2, 4]"],
                        lookup("denoise-store"), str(path))
    assert params == {"model_path": "m.pt", "store_path": "s.zarr", "out_dir": "o", "spps": [2, 4]}


def test_list_items_are_addressed_by_index():
    path = REPO / "configs" / "quickstart.yaml"
    params = parameters(load(path), ["config.dataset.spaces.0.train_count=9"], lookup("generate-dataset"), str(path))
    assert params["config"]["dataset"]["spaces"][0]["train_count"] == 9
    with pytest.raises(SpecError, match="3 is not an index"):
        parameters(load(path), ["config.dataset.spaces.3.train_count=9"], lookup("generate-dataset"), str(path))


@pytest.mark.parametrize("config", ["quickstart.yaml", "library.yaml"])
def test_served_parameters_carry_only_what_the_config_sets(config):
    """A worker validates the parameters into a RunConfig: defaults the user never set must not
    arrive as set values (a fine-tuning run would take them for architecture it asked for)."""
    from pipeline.train.warm_start import warm_start
    from schemas.run import RunConfig

    path = REPO / "configs" / config
    cfg = load(path)
    for name in ("train", "full-pipeline", "scheduled-training"):
        served = RunConfig.model_validate(parameters(cfg, [], lookup(name), str(path))["config"])
        assert served == cfg
        assert served.training.model_fields_set == cfg.training.model_fields_set
    if cfg.training.init_from is not None:  # the quickstart fine-tunes the shipped model
        assert warm_start(served.training).cfg.backbone == "unet"
