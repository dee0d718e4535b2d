import math

import pytest

from pipeline.train.schedule import phase_at
from schemas.run import TrainingConfig


def test_cosine_pretraining_then_finetuning_at_a_lower_rate():
    cfg = TrainingConfig(steps=100, finetune_steps=50, finetune_loss="ssim", learning_rate=1e-3,
                         finetune_lr_scale=0.1)
    first, middle, switch, last = (phase_at(cfg, s, 0.0) for s in (0, 50, 100, 149))
    assert (first.name, first.loss, first.lr) == ("pretrain", "mape", pytest.approx(1e-3))
    assert middle.lr == pytest.approx(0.5e-3 * (1 + math.cos(math.pi * 0.5)))
    assert (switch.name, switch.loss, switch.lr) == ("finetune", "ssim", pytest.approx(1e-4))
    assert last.name == "finetune" and 0 < last.lr < 1e-5 and not last.done
    assert phase_at(cfg, 150, 0.0).done


def test_step_decay_and_time_budget():
    cfg = TrainingConfig(steps=1000, lr_schedule="step", lr_decay=0.5, lr_decay_steps=100, learning_rate=1e-2)
    assert [phase_at(cfg, s, 0.0).lr for s in (0, 99, 100, 250)] == pytest.approx([1e-2, 1e-2, 5e-3, 2.5e-3])
    timed = cfg.model_copy(update={"time_budget_s": 10.0})
    assert not phase_at(timed, 5, 9.9).done and phase_at(timed, 5, 10.0).done


def test_finetune_needs_both_settings():
    with pytest.raises(ValueError, match="finetune"):
        TrainingConfig(finetune_steps=10)
    with pytest.raises(ValueError, match="finetune"):
        TrainingConfig(finetune_loss="ssim")
