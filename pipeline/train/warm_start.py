"""Fine-tuning a trained model: ``training.init_from`` names a checkpoint (e.g. a shipped library
model) whose weights and normalisation statistics start the run.

The network is the checkpoint's: its architecture fields (``schemas.run.ARCHITECTURE_FIELDS``)
are taken from it, and any such field the run config sets explicitly must agree (a
CheckpointError, a ValueError, names each one that does not). Steps, learning rate, loss and
the rest are the run's own. The normalisers are not refitted: the features keep the statistics
the weights were trained with.
"""
from __future__ import annotations

from dataclasses import dataclass

import torch

from pipeline.train.checkpoint import CheckpointError, read_checkpoint
from schemas.io import repo_path
from schemas.run import ARCHITECTURE_FIELDS, TrainingConfig


@dataclass(frozen=True)
class WarmStart:
    """The run's configuration with the start checkpoint's architecture, and its weights (None
    when the run starts from scratch)."""

    cfg: TrainingConfig
    state_dict: dict[str, torch.Tensor] | None
    source: dict | None


def warm_start(cfg: TrainingConfig) -> WarmStart:
    """Resolve ``cfg.init_from`` (no-op when unset)."""
    if cfg.init_from is None:
        return WarmStart(cfg, None, None)
    try:
        ckpt = read_checkpoint(str(repo_path(cfg.init_from)))
    except (OSError, ValueError) as exc:
        raise CheckpointError(f"training.init_from: {exc}") from None
    saved = TrainingConfig.model_validate(ckpt["config"])
    clash = {f: (getattr(cfg, f), getattr(saved, f)) for f in ARCHITECTURE_FIELDS
             if f in cfg.model_fields_set and getattr(cfg, f) != getattr(saved, f)}
    if clash:
        detail = ", ".join(f"training.{f}: {mine!r} (the checkpoint's: {theirs!r})"
                           for f, (mine, theirs) in clash.items())
        raise CheckpointError(f"training.init_from {cfg.init_from}: a fine-tuned network keeps its architecture; "
                              f"{detail}; remove these fields or set them as the checkpoint has them")
    resolved = cfg.model_copy(update={f: getattr(saved, f) for f in ARCHITECTURE_FIELDS})
    source = {"path": cfg.init_from, "steps": int(ckpt["steps"]),
              **{k: ckpt["extra"][k] for k in ("data", "validation") if k in ckpt.get("extra", {})}}
    return WarmStart(resolved, ckpt["state_dict"], source)
