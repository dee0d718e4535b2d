"""Training loop: Adam on MAPE over random patch batches, until ``steps`` or ``time_budget_s``.

Writes OUT_DIR/model.pt (checkpoint, see ``checkpoint``) and OUT_DIR/loss.json (per-step loss
curve and a summary). The learning rate follows a cosine from ``learning_rate`` to 0 over the
run's progress, max(step / steps, elapsed / time_budget_s), so a time-limited run also anneals.
"""
from __future__ import annotations

import json
import math
import os
import time
import uuid
from collections.abc import Callable, Iterator

import numpy as np
import torch

from pipeline.patches.dataset import PatchChunks, iterate_batches
from pipeline.train.checkpoint import build_model, save_checkpoint
from pipeline.train.device import resolve_device
from pipeline.train.loss import mape
from pipeline.train.preprocess import (
    INPUT_BUFFERS, Standardizer, features, fit_standardizer, network_inputs, sanitize, to_tensors,
)
from schemas.run import TrainingConfig

#: Standardisation statistics use at most this many chunks (16 patches each), evenly spaced.
STATS_MAX_CHUNKS = 128
CHECKPOINT_NAME = "model.pt"
LOSS_NAME = "loss.json"

#: progress(step, loss) after each optimiser step.
Progress = Callable[[int, float], None]


def _feature_batches(chunks: PatchChunks, device: torch.device) -> Callable[[], Iterator[torch.Tensor]]:
    picks = np.unique(np.linspace(0, len(chunks) - 1, min(len(chunks), STATS_MAX_CHUNKS)).round().astype(int))

    def batches() -> Iterator[torch.Tensor]:
        for i in picks:
            clean, _ = sanitize(to_tensors(chunks[int(i)], INPUT_BUFFERS, device))
            yield features(clean)

    return batches


def fit_patch_standardizer(chunks: PatchChunks, device: torch.device) -> Standardizer:
    """Feature statistics over (up to ``STATS_MAX_CHUNKS`` chunks of) the patch store."""
    return fit_standardizer(_feature_batches(chunks, device))


def _write_json(path: str, data: dict) -> None:
    tmp = f"{path}.tmp-{uuid.uuid4().hex[:8]}"
    with open(tmp, "w") as f:
        json.dump(data, f)
    os.replace(tmp, path)


def train(patch_store: str, cfg: TrainingConfig, out_dir: str, progress: Progress | None = None) -> str:
    """Train a KPCN on the patch store at ``patch_store``; returns the checkpoint's path."""
    start = time.monotonic()
    torch.manual_seed(cfg.seed)
    device = resolve_device(cfg.device)
    os.makedirs(out_dir, exist_ok=True)
    chunks = PatchChunks(patch_store, (*INPUT_BUFFERS, "reference"))
    standardizer = fit_patch_standardizer(chunks, device)
    model = build_model(cfg).to(device)
    optimizer = torch.optim.Adam(model.parameters(), lr=cfg.learning_rate)
    batches = iterate_batches(chunks, cfg.batch_size, cfg.seed)
    losses: list[float] = []
    nonfinite = 0
    model.train()
    train_start = time.monotonic()
    step = 0
    while step < cfg.steps:
        elapsed = time.monotonic() - start
        done = step / cfg.steps
        if cfg.time_budget_s is not None:
            done = max(done, elapsed / cfg.time_budget_s)
        if done >= 1.0:
            break
        for group in optimizer.param_groups:
            group["lr"] = cfg.learning_rate * 0.5 * (1.0 + math.cos(math.pi * done))
        batch = to_tensors(next(batches), chunks.names, device)
        x, color, bad = network_inputs(batch, standardizer)
        reference, bad_ref = sanitize({"reference": batch["reference"]})
        nonfinite += bad + bad_ref
        loss = mape(model(x, color), reference["reference"])
        optimizer.zero_grad(set_to_none=True)
        loss.backward()
        optimizer.step()
        step += 1
        losses.append(loss.item())
        if progress is not None:
            progress(step, losses[-1])
    train_s = time.monotonic() - train_start
    summary = {
        "steps": step, "train_s": train_s, "total_s": time.monotonic() - start,
        "steps_per_s": step / train_s if train_s > 0 else 0.0, "device": str(device),
        "patches": chunks.count, "nonfinite_replaced": nonfinite,
        "final_loss": float(np.mean(losses[-20:])) if losses else None,
    }
    path = os.path.join(out_dir, CHECKPOINT_NAME)
    save_checkpoint(path, model, cfg, standardizer, step, extra=summary)
    _write_json(os.path.join(out_dir, LOSS_NAME), {"loss": losses, **summary})
    return path
