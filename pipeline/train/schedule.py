"""Learning rate and loss over a run: pre-training, then optional fine-tuning (Vogels 2016, §4.4.2, §7.5).

Progress p = step / total_steps, or, with a time budget, max(that, elapsed / budget); the run
ends at p = 1. Pre-training covers p < steps / total_steps with ``loss`` at ``learning_rate``,
fine-tuning the rest with ``finetune_loss`` at ``learning_rate * finetune_lr_scale``. Within a
phase the rate follows ``lr_schedule``: 'cosine' from the phase's rate to 0 over the phase's
progress, or 'step': x ``lr_decay`` every ``lr_decay_steps`` of the phase's steps (Adam with step
decay, §7). The schedule is a pure function of (step, elapsed), so it resumes exactly.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

from schemas.run import TrainingConfig


@dataclass(frozen=True)
class Phase:
    name: str  # 'pretrain' or 'finetune'
    loss: str
    lr: float
    done: bool


def phase_at(cfg: TrainingConfig, step: int, elapsed_s: float) -> Phase:
    """The phase, loss and learning rate of the step after ``step`` steps and ``elapsed_s`` seconds."""
    progress = step / cfg.total_steps
    if cfg.time_budget_s is not None:
        progress = max(progress, elapsed_s / cfg.time_budget_s)
    boundary = cfg.steps / cfg.total_steps
    if cfg.finetune_loss is not None and progress >= boundary:
        name, loss, base = "finetune", cfg.finetune_loss, cfg.learning_rate * cfg.finetune_lr_scale
        local, local_step = (progress - boundary) / (1 - boundary), max(0, step - cfg.steps)
    else:
        name, loss, base = "pretrain", cfg.loss, cfg.learning_rate
        local, local_step = progress / boundary, step
    if cfg.lr_schedule == "cosine":
        lr = base * 0.5 * (1.0 + math.cos(math.pi * min(local, 1.0)))
    else:
        lr = base * cfg.lr_decay ** (local_step // cfg.lr_decay_steps)
    return Phase(name=name, loss=loss, lr=lr, done=progress >= 1.0)
