"""Fine-tuning from a checkpoint: its architecture and statistics, the run's own steps."""
import json

import pytest
import torch

from pipeline.train.checkpoint import load_denoiser
from pipeline.train.loop import train


def test_fine_tuning_starts_from_the_checkpoint_and_keeps_its_network(trained, synthetic_store, tiny_cfg,
                                                                        tmp_path):
    from schemas.run import TrainingConfig

    cfg = TrainingConfig(init_from=trained, steps=5, learning_rate=1e-4, batch_size=8, device="cpu")
    assert cfg.channels == 32 != tiny_cfg.channels and cfg.blocks == 2 != tiny_cfg.blocks  # another network
    result = train(synthetic_store, cfg, str(tmp_path / "ft"))
    tuned, base = load_denoiser(result), load_denoiser(trained)
    assert tuned.cfg.channels == tiny_cfg.channels and tuned.cfg.blocks == tiny_cfg.blocks
    assert tuned.steps == 5
    sa, sb = tuned.model.state_dict(), base.model.state_dict()
    stats = [k for k in sa if "normalizer" in k]
    assert stats and all(torch.equal(sa[k], sb[k]) for k in stats)  # statistics kept, not refitted
    assert any(not torch.equal(sa[k], sb[k]) for k in sa if k not in stats)  # weights moved
    log = json.load(open(tmp_path / "ft" / "loss.json"))
    assert log["init_from"]["path"] == trained and log["init_from"]["steps"] == 100


def test_fine_tuning_refuses_another_architecture(trained, synthetic_store, tmp_path):
    from schemas.run import TrainingConfig

    cfg = TrainingConfig(init_from=trained, kernel_size=7, steps=2, device="cpu")
    with pytest.raises(ValueError, match=r"training.kernel_size: 7 \(the checkpoint's: 5\)"):
        train(synthetic_store, cfg, str(tmp_path / "bad"))
    with pytest.raises(ValueError, match="training.init_from"):
        train(synthetic_store, TrainingConfig(init_from=str(tmp_path / "none.pt"), steps=2, device="cpu"),
              str(tmp_path / "none"))
