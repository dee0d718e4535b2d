"""The shipped library models in models/: present, described by their cards, denoising a real
render of the pipeline, and a starting point the quickstart fine-tunes from."""
import hashlib

import numpy as np
import pytest
import torch

from pipeline.dataset.plan import training_fingerprint, training_records
from pipeline.score.metrics import relmse
from pipeline.store import DatasetStore
from pipeline.train.checkpoint import load_denoiser
from pipeline.train.shipped import SHIPPED, default_model, read_card, shipped_model, shipped_oidn
from schemas.features import FEATURE_SETS
from schemas.io import load, repo_path
from schemas.run import RunConfig
from tests.conftest import REPO


@pytest.mark.parametrize("feature_set", list(SHIPPED))
def test_each_shipped_model_matches_its_card(feature_set):
    path = shipped_model(feature_set)
    assert path.is_file(), f"{path} missing: retrain it with `mcdp models retrain --feature-set {feature_set}`"
    card = read_card(path)
    assert card is not None and card["feature_set"] == feature_set
    assert card["sha256"] == hashlib.sha256(path.read_bytes()).hexdigest()  # the card describes this file
    assert card["bytes"] == path.stat().st_size < 8e6  # small enough to commit
    assert card["retrain"] == f"mcdp models retrain --feature-set {feature_set}"
    # trained on today's library's training and validation items, else retrain (its test items and
    # evaluation references may change: they shape only what the model is judged on)
    library = load(REPO / "configs" / "library.yaml")
    assert [{k: v for k, v in s.items() if k != "test_count"} for s in card["data"]["spaces"]] == \
        training_records(library.dataset)
    assert card["data"]["training_fingerprint"] == training_fingerprint(library.dataset)
    assert card["steps"] > 0 and card["stopped_by"] in ("steps", "early_stopping")
    denoiser = load_denoiser(str(path))
    assert denoiser.cfg.feature_set == feature_set and denoiser.model.input_buffers == FEATURE_SETS[feature_set].buffers


def test_denoise_runs_a_shipped_oidn_fine_tune_for_the_richest_layers_given(tmp_path, monkeypatch):
    from pipeline.oidn.checkpoint import save_oidn_checkpoint
    from pipeline.oidn.denoiser import OIDNNetwork
    from pipeline.train import shipped

    monkeypatch.setattr(shipped, "MODELS_DIR", tmp_path)  # none shipped (today's models/): OIDN's stock networks
    full = FEATURE_SETS["full"].buffers
    assert default_model([*full, "extra"]) == "oidn:rt_hdr_alb_nrm"
    assert default_model(["color", "albedo", "depth"]) == "oidn:rt_hdr_alb"
    assert default_model(["color", "normal"]) == "oidn:rt_hdr"
    save_oidn_checkpoint(shipped_oidn("rt_hdr"), OIDNNetwork.stock("rt_hdr"), steps=1)  # one shipped
    assert default_model(["color", "normal"]) == str(tmp_path / "library-rt-hdr.pt")
    assert default_model(["color", "albedo", "normal"]) == "oidn:rt_hdr_alb_nrm"


@pytest.mark.parametrize("feature_set", list(SHIPPED))
def test_shipped_models_denoise_a_real_render_far_below_its_noise(feature_set, tiny_store):
    """On the tiny store's test item (living room, 32x32, 256-spp reference), at 4 spp."""
    store = DatasetStore(tiny_store)
    item = store.read_item(store.complete_items("test")[0])
    buffers = item.buffers(4)
    out = load_denoiser(str(shipped_model(feature_set))).denoise(buffers)
    assert out.shape == buffers["color"].shape and np.isfinite(out).all()
    noisy, denoised = relmse(buffers["color"], item.reference), relmse(out, item.reference)
    assert denoised < 0.5 * noisy, (feature_set, denoised, noisy)


def test_the_quickstart_settings_fine_tune_the_shipped_model(tiny_store, tmp_path):
    from pipeline.patches.extract import extract_store
    from pipeline.train.loop import train

    quick = load(REPO / "configs" / "quickstart.yaml")  # its own init_from: tests/train/test_oidn_finetune.py
    patches = str(tmp_path / "patches.zarr")
    extract_store(DatasetStore(tiny_store), quick.patches.model_copy(update={"size": 16, "per_item": 4}), patches)
    cfg = quick.training.model_copy(update={"init_from": str(shipped_model("full")), "steps": 3, "batch_size": 4,
                                            "validate_every": 0, "device": "cpu"})
    tuned = load_denoiser(train(patches, cfg, str(tmp_path / "ft")))
    base = load_denoiser(str(shipped_model("full")))
    assert tuned.steps == 3
    assert (tuned.cfg.channels, tuned.cfg.kernel_size) == (base.cfg.channels, base.cfg.kernel_size)
    moved = [k for k, v in tuned.model.state_dict().items() if not torch.equal(v, base.model.state_dict()[k])]
    assert moved  # three steps from the shipped weights, not a fresh network


def test_a_shipped_model_named_by_a_config_is_found_in_any_checkout():
    """A config loaded on a client names the shipped model repository-relative, so the worker
    that runs it (another checkout or image) reads its own copy."""
    cfg = load(REPO / "configs" / "quickstart.yaml")
    cfg.training = cfg.training.model_copy(update={"init_from": "models/library-full.pt"})
    received = RunConfig.model_validate(cfg.model_dump(mode="json", exclude_unset=True))
    assert received.training.init_from == "models/library-full.pt"
    assert repo_path(received.training.init_from) == shipped_model("full")
    sent = load(REPO / "configs" / "quickstart.yaml").model_dump(mode="json", exclude_unset=True)
    assert RunConfig.model_validate(sent).training.init_from == "oidn:rt_hdr_alb_nrm"  # a name, in any checkout
