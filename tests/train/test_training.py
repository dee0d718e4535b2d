import json
import os

import numpy as np
import pytest
import torch

from pipeline.patches.dataset import PatchChunks
from pipeline.train.checkpoint import Denoiser, build_model, load_denoiser, save_checkpoint
from pipeline.train.loop import fit_patch_standardizer, train
from pipeline.train.loss import mape, relmse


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


def test_run_writes_loss_curve_and_no_temporaries(trained):
    out_dir = os.path.dirname(trained)
    assert sorted(os.listdir(out_dir)) == ["loss.json", "model.pt"]
    log = json.load(open(os.path.join(out_dir, "loss.json")))
    assert log["steps"] == 100 and len(log["loss"]) == 100 and log["device"] == "cpu"
    assert np.mean(log["loss"][-20:]) < np.mean(log["loss"][:20])
    assert log["nonfinite_replaced"] == 0 and log["steps_per_s"] > 0


def test_training_is_seeded(synthetic_store, tiny_cfg, tmp_path):
    cfg = tiny_cfg.model_copy(update={"steps": 5})
    calls = []
    a = train(synthetic_store, cfg, str(tmp_path / "a"), progress=lambda step, loss: calls.append((step, loss)))
    b = train(synthetic_store, cfg, str(tmp_path / "b"))
    c = train(synthetic_store, cfg.model_copy(update={"seed": 1}), str(tmp_path / "c"))
    assert [s for s, _ in calls] == [1, 2, 3, 4, 5] and all(np.isfinite(l) for _, l in calls)
    sa, sb, sc = (torch.load(p, weights_only=True)["state_dict"] for p in (a, b, c))
    assert all(torch.equal(sa[k], sb[k]) for k in sa)
    assert not all(torch.equal(sa[k], sc[k]) for k in sa)


def test_time_budget_stops_the_run(synthetic_store, tiny_cfg, tmp_path):
    cfg = tiny_cfg.model_copy(update={"steps": 10**6, "time_budget_s": 1.5})
    train(synthetic_store, cfg, str(tmp_path))
    log = json.load(open(tmp_path / "loss.json"))
    assert log["steps"] < 10**6 and 1.5 <= log["total_s"] < 1.5 + 5


def test_checkpoint_round_trip_is_exact(synthetic_store, tiny_cfg, held_out, tmp_path):
    torch.manual_seed(3)
    model = build_model(tiny_cfg)
    for p in model.parameters():
        torch.nn.init.normal_(p, std=0.1)  # non-trivial kernels, unlike the zero-initialised logits
    std = fit_patch_standardizer(PatchChunks(synthetic_store), torch.device("cpu"))
    original = Denoiser(model, std, tiny_cfg, steps=0, device=torch.device("cpu"))
    path = str(tmp_path / "model.pt")
    save_checkpoint(path, model, tiny_cfg, std, steps=0, extra={"note": "test"})
    assert os.listdir(tmp_path) == ["model.pt"]
    loaded = load_denoiser(path)
    assert loaded.cfg == tiny_cfg and torch.equal(loaded.standardizer.mean, std.mean)
    for item in held_out[:2]:
        buffers = item.buffers(4)
        out = loaded.denoise(buffers)
        assert out.shape == (32, 40, 3) and out.dtype == np.float32
        assert np.array_equal(out, original.denoise(buffers))
        assert not np.array_equal(out, buffers["color"])


def test_load_rejects_foreign_checkpoints(trained, tmp_path):
    ckpt = torch.load(trained, weights_only=True)
    for change, match in [({"version": 99}, "version"), ({"features": {"log_color": 3}}, "features")]:
        path = str(tmp_path / "bad.pt")
        torch.save({**ckpt, **change}, path)
        with pytest.raises(ValueError, match=match):
            load_denoiser(path)


def test_denoise_sanitises_non_finite_input(trained, held_out):
    buffers = held_out[0].buffers(2)
    buffers["color"][3, 4] = [np.nan, np.inf, 1.0]
    out = load_denoiser(trained).denoise(buffers)
    assert np.isfinite(out).all()
