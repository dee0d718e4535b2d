import json
import os

import numpy as np
import pytest
import torch

from pipeline.patches.dataset import PatchChunks
from pipeline.train.checkpoint import Denoiser, load_denoiser, save_checkpoint
from pipeline.train.loop import fit_normalizers, train
from pipeline.train.loss import mape, relmse
from pipeline.train.model import DenoisingNet
from tests.train.helpers import randomize, resealed


def _score(metric, denoiser: Denoiser, items, spp: int) -> tuple[float, float]:
    """(noisy, denoised) mean metric over items at total ``spp``."""
    noisy, denoised = [], []
    for item in items:
        buffers, ref = item.buffers(spp), torch.from_numpy(item.reference)
        noisy.append(float(metric(torch.from_numpy(buffers["color"]), ref)))
        denoised.append(float(metric(torch.from_numpy(denoiser.denoise(buffers)), ref)))
    return float(np.mean(noisy)), float(np.mean(denoised))


def test_short_run_beats_the_noisy_input_on_held_out_items(trained, held_out):
    denoiser = load_denoiser(trained)
    assert denoiser.steps == 100
    for spp in (2, 4, 8):
        noisy, denoised = _score(mape, denoiser, held_out, spp)
        assert denoised < 0.8 * noisy, (spp, noisy, denoised)
        noisy, denoised = _score(relmse, denoiser, held_out, spp)
        assert denoised < noisy, (spp, noisy, denoised)


def test_run_writes_checkpoint_and_curves_and_no_temporaries(trained):
    out_dir = os.path.dirname(trained)
    assert os.path.basename(trained) == "model.pt"
    assert sorted(os.listdir(out_dir)) == ["last.pt", "loss.json", "loss.png", "model.pt"]
    assert "training" in torch.load(os.path.join(out_dir, "last.pt"), weights_only=True)
    assert "training" not in torch.load(trained, weights_only=True)
    log = json.load(open(os.path.join(out_dir, "loss.json")))
    assert log["steps"] == 100 and len(log["loss"]) == 100 and log["device"] == "cpu"
    assert np.mean(log["loss"][-20:]) < np.mean(log["loss"][:20])
    assert log["nonfinite_replaced"] == 0 and log["steps_per_s"] > 0 and log["stopped_by"] == "steps"
    assert log["phases"] == [["pretrain", 0]] and log["validations"] == []
    assert open(os.path.join(out_dir, "loss.png"), "rb").read(8) == b"\x89PNG\r\n\x1a\n"


def test_training_is_seeded(synthetic_store, tiny_cfg, tmp_path):
    cfg = tiny_cfg.model_copy(update={"steps": 5})
    calls = []
    a = train(synthetic_store, cfg, str(tmp_path / "a"), progress=lambda step, loss: calls.append((step, loss)))
    b = train(synthetic_store, cfg, str(tmp_path / "b"))
    c = train(synthetic_store, cfg.model_copy(update={"seed": 1}), str(tmp_path / "c"))
    assert [s for s, _ in calls] == [1, 2, 3, 4, 5] and all(np.isfinite(v) for _, v in calls)
    sa, sb, sc = (torch.load(p, weights_only=True)["state_dict"] for p in (a, b, c))
    assert all(torch.equal(sa[k], sb[k]) for k in sa)
    assert not all(torch.equal(sa[k], sc[k]) for k in sa)


def test_time_budget_stops_the_run(synthetic_store, tiny_cfg, tmp_path):
    cfg = tiny_cfg.model_copy(update={"steps": 10**6, "time_budget_s": 1.5})
    train(synthetic_store, cfg, str(tmp_path))
    log = json.load(open(tmp_path / "loss.json"))
    assert log["steps"] < 10**6 and 1.5 <= log["total_s"] < 1.5 + 5


def test_checkpoint_round_trip_is_exact(synthetic_store, tiny_cfg, held_out, tmp_path):
    model = randomize(DenoisingNet(tiny_cfg), std=0.1)
    fit_normalizers(model, PatchChunks(synthetic_store), "zca", torch.device("cpu"))
    original = Denoiser(model, tiny_cfg, steps=0, device=torch.device("cpu"))
    path = str(tmp_path / "model.pt")
    save_checkpoint(path, model, tiny_cfg, steps=0, extra={"note": "test"})
    assert os.listdir(tmp_path) == ["model.pt"]
    loaded = load_denoiser(path)
    assert loaded.cfg == tiny_cfg
    assert torch.equal(loaded.model.nets[0].normalizer.matrix, model.nets[0].normalizer.matrix)
    for item in held_out[:2]:
        buffers = item.buffers(4)
        out = loaded.denoise(buffers)
        assert out.shape == (32, 40, 3) and out.dtype == np.float32
        assert np.array_equal(out, original.denoise(buffers))
        assert not np.array_equal(out, buffers["color"])


def test_load_rejects_foreign_checkpoints(trained, tmp_path):
    ckpt = torch.load(trained, weights_only=True)
    for change, match in [({"version": 2}, "retrain"), ({"features": {"log_color": 3}}, "features")]:  # 2: reflect pads
        path = str(tmp_path / "bad.pt")
        torch.save(resealed({**ckpt, **change}), path)
        with pytest.raises(ValueError, match=match):
            load_denoiser(path)


def test_denoise_sanitises_non_finite_input_and_names_bad_buffers(trained, held_out):
    buffers = held_out[0].buffers(2)
    buffers["color"][3, 4] = [np.nan, np.inf, 1.0]
    denoiser = load_denoiser(trained)
    assert np.isfinite(denoiser.denoise(buffers)).all()
    with pytest.raises(ValueError, match="missing input buffers: normal_var, visibility"):
        denoiser.denoise({k: v for k, v in buffers.items() if k not in ("normal_var", "visibility")})
    with pytest.raises(ValueError, match="albedo"):
        denoiser.denoise({**buffers, "albedo": buffers["albedo"][:-1]})


def test_finetuning_phase_and_validation_with_early_stopping(synthetic_store, tiny_cfg, held_out, tmp_path):
    cfg = tiny_cfg.model_copy(update={"steps": 6, "finetune_steps": 4, "finetune_loss": "msssim",
                                      "validate_every": 2})
    result = train(synthetic_store, cfg, str(tmp_path / "ft"), validation=held_out[:1])
    log = json.load(open(tmp_path / "ft" / "loss.json"))
    assert log["phases"] == [["pretrain", 0], ["finetune", 6]] and len(log["loss"]) == 10
    assert [v["step"] for v in log["validations"]] == [2, 4, 6, 8, 10]
    best = torch.load(tmp_path / "ft" / "best.pt", weights_only=True)
    assert load_denoiser(result).steps == best["steps"] == log["best"]["step"]
    model = torch.load(result, weights_only=True)["state_dict"]
    assert all(torch.equal(model[k], best["state_dict"][k]) for k in model)
    assert log["best"]["relmse"] == min(v["relmse"] for v in log["validations"])
    wild = tiny_cfg.model_copy(update={"steps": 40, "learning_rate": 1.0, "loss": "mse", "validate_every": 1,
                                       "early_stopping_patience": 2})
    train(synthetic_store, wild, str(tmp_path / "es"), validation=held_out[:1])
    log = json.load(open(tmp_path / "es" / "loss.json"))
    assert log["stopped_by"] == "early_stopping" and log["steps"] < 40 and log["steps_planned"] == 40
    assert log["steps"] - log["best"]["step"] == 2


class _SlowClock:
    """``time.monotonic`` of a machine where every call takes ``step_s`` (a loaded machine)."""

    def __init__(self, step_s: float):
        self.now, self.step_s = 0.0, step_s

    def __call__(self) -> float:
        self.now += self.step_s
        return self.now


def test_steps_not_load_decide_when_training_ends(synthetic_store, tiny_cfg, tmp_path, monkeypatch):
    from pipeline.train import loop

    monkeypatch.setattr(loop, "monotonic", _SlowClock(60.0))  # a minute per clock read of the loop
    cfg = tiny_cfg.model_copy(update={"steps": 12})
    train(synthetic_store, cfg, str(tmp_path / "steps"))
    log = json.load(open(tmp_path / "steps" / "loss.json"))
    assert log["steps"] == 12 and log["stopped_by"] == "steps"
    budgeted = cfg.model_copy(update={"time_budget_s": 600.0})
    train(synthetic_store, budgeted, str(tmp_path / "budget"))
    log = json.load(open(tmp_path / "budget" / "loss.json"))
    assert log["stopped_by"] == "time_budget" and 0 < log["steps"] < 12 and log["steps_planned"] == 12


def test_validation_items_come_from_a_dataset_store(tmp_path):
    from pipeline.store import DatasetStore
    from pipeline.store.synthetic import synthetic_item
    from pipeline.train.validate import validation_items

    store = DatasetStore.create(str(tmp_path / "d.zarr"), {"fingerprint": "test"})
    for index, split in enumerate(["train", "validation", "validation"]):
        item = synthetic_item(index, height=16, width=16, ladder=[1], split=split)
        store.write_item(index, item.halves, item.reference, {"split": split, "ladder": item.ladder})
    assert [it.index for it in validation_items(str(tmp_path / "d.zarr"))] == [1, 2]
    DatasetStore.create(str(tmp_path / "e.zarr"), {"fingerprint": "test"})
    with pytest.raises(ValueError, match="no complete validation items"):
        validation_items(tmp_path / "e.zarr")


def test_validation_over_several_scenes_scores_each_scene(synthetic_store, tiny_cfg, tmp_path):
    """Validation items of two scenes: each validation also records every scene's relMSE (mean
    over its items and spp), and loss.png gets the per-scene panel."""
    from pipeline.score.loop import score
    from pipeline.score.method import Method
    from pipeline.store.synthetic import synthetic_item

    items = [synthetic_item(200 + i, ladder=[1, 2, 4], split="validation", scene=scene)
             for i, scene in enumerate(["attic", "attic", "cellar"])]
    cfg = tiny_cfg.model_copy(update={"steps": 2, "validate_every": 1})
    result = train(synthetic_store, cfg, str(tmp_path / "run"), validation=items)
    log = json.load(open(tmp_path / "run" / "loss.json"))
    assert [sorted(v["by_scene"]) for v in log["validations"]] == [["attic", "cellar"]] * 2
    rows = score([Method("m", load_denoiser(result).denoise)], items, metrics=("relmse",))
    best = next(v for v in log["validations"] if v["step"] == log["best"]["step"])  # model.pt's
    for scene in ("attic", "cellar"):
        expected = np.mean([r.values["relmse"] for r in rows if r.scene == scene])
        assert best["by_scene"][scene] == pytest.approx(expected, rel=1e-6)
    assert best["relmse"] == pytest.approx(np.mean([r.values["relmse"] for r in rows]), rel=1e-6)
    one = train(synthetic_store, cfg, str(tmp_path / "one"), validation=items[:2])
    assert "by_scene" not in json.load(open(tmp_path / "one" / "loss.json"))["validations"][0] and one


def test_ema_keeps_the_moving_average_starting_at_the_start(synthetic_store, trained, tmp_path):
    """With ``ema_decay`` d, one step from ``trained``'s weights w0 to w1 keeps d w0 + (1 - d) w1
    (the start counts as averaged); last.pt holds the trained weights and the average."""
    from pipeline.train.checkpoint import read_checkpoint
    from schemas.run import TrainingConfig

    cfg = TrainingConfig(init_from=trained, steps=1, learning_rate=1e-2, batch_size=8, device="cpu", ema_decay=0.75)
    result = train(synthetic_store, cfg, str(tmp_path / "ema"))
    w0 = read_checkpoint(trained)["state_dict"]
    last, kept = read_checkpoint(str(tmp_path / "ema" / "last.pt")), read_checkpoint(result)["state_dict"]
    w1 = last["state_dict"]
    moved = [k for k in w0 if w0[k].is_floating_point() and not torch.equal(w0[k], w1[k])]
    assert moved
    for k in moved:
        torch.testing.assert_close(kept[k], 0.75 * w0[k] + 0.25 * w1[k])
    assert all(torch.equal(last["training"]["ema"]["state_dict"][k], kept[k]) for k in kept)


def test_checkpoints_rank_every_scene_alike_and_losses_to_the_start_are_named():
    from pipeline.train.validate import losses_to_start, selection_score

    start = {"step": 0, "relmse": 0.0106, "by_scene": {"kitchen": 0.02, "living_room": 0.0012}}
    pooled_better = {"step": 100, "relmse": 0.0093, "by_scene": {"kitchen": 0.0172, "living_room": 0.0014}}
    balanced = {"step": 200, "relmse": 0.0105, "by_scene": {"kitchen": 0.0198, "living_room": 0.0011}}
    assert pooled_better["relmse"] < start["relmse"] and selection_score(pooled_better) > selection_score(start)
    assert selection_score(balanced) < selection_score(start)
    assert selection_score({"step": 3, "relmse": 0.5}) == 0.5  # one scene: the relMSE itself
    assert losses_to_start([start, pooled_better], pooled_better) == [
        "scene living_room: relMSE 0.0014 is 1.167x the start's 0.0012 (step 100)"]
    assert losses_to_start([start, balanced], balanced) == []
    assert losses_to_start([start, balanced], start) == [
        "no checkpoint scored better than step 0 (the start) on validation"]
    one = [{"step": 0, "relmse": 1.0}, {"step": 5, "relmse": 1.2}]
    assert losses_to_start(one, one[1]) == ["validation: relMSE 1.2 is 1.200x the start's 1 (step 5)"]
