"""Fine-tuning a trained model: ``training.init_from`` names a checkpoint (e.g. a shipped library
model) whose weights and normalisation statistics start the run, or ``oidn:NETWORK``: OIDN's
network (``schemas.oidn.OIDN_NETWORKS``) with the weights OIDN ships.

The network is the start's: its architecture fields (``schemas.run.ARCHITECTURE_FIELDS``; for
OIDN's network ``oidn_network``) are taken from it, and any such field the run config sets
explicitly must agree (a CheckpointError, a ValueError, names each one that does not). Steps,
learning rate, loss and the rest are the run's own; for OIDN's network the fields the config
leaves unset take ``OIDN_DEFAULTS`` (a fine-tuning rate, OIDN's loss, a moving average of the
weights). The normalisers are not refitted: the features keep the statistics the weights were
trained with.
"""
from __future__ import annotations

from dataclasses import dataclass

import torch

from pipeline.oidn.checkpoint import NOTICE
from pipeline.train.checkpoint import CheckpointError, read_checkpoint
from pipeline.train.oidn_net import OidnNet
from schemas.io import repo_path
from schemas.oidn import OIDN_NETWORKS, oidn_network_of
from schemas.run import ARCHITECTURE_FIELDS, TrainingConfig

#: Training fields of an OIDN fine-tune that the config leaves unset: Adam at a fine-tuning rate,
#: OIDN's own loss (``pipeline.train.loss.l1_msssim``) and the moving average of the weights kept
#: (docs/oidn-training.md: on the quickstart, 1e-4 with the average reached 0.90x stock on
#: validation, smoothly; 5e-5 without it 0.93x at one checkpoint, up to 1.05x at the next).
OIDN_DEFAULTS = {"learning_rate": 1e-4, "loss": "l1_msssim", "ema_decay": 0.99}


@dataclass(frozen=True)
class WarmStart:
    """The run's configuration with the start's architecture, its weights (None when the run
    starts from scratch), where they came from, and (OIDN's family) the network, its input set
    and the notice the model carries."""

    cfg: TrainingConfig
    state_dict: dict[str, torch.Tensor] | None
    source: dict | None
    oidn: dict | None = None


def oidn_record(name: str) -> dict:
    """What a model derived from OIDN network ``name`` carries: network, input set, size, notice."""
    spec = OIDN_NETWORKS[name]
    return {"network": name, "inputs": spec.inputs, "buffers": list(spec.buffers), "size": spec.size,
            "clean_aux": spec.clean_aux, "notice": NOTICE}


def _oidn_defaults(cfg: TrainingConfig, resolved: TrainingConfig) -> TrainingConfig:
    """``resolved`` with ``OIDN_DEFAULTS`` for the fields ``cfg`` leaves unset, when it is OIDN's network."""
    if not resolved.oidn_network:
        return resolved
    return resolved.model_copy(update={k: v for k, v in OIDN_DEFAULTS.items() if k not in cfg.model_fields_set})


def _oidn_start(cfg: TrainingConfig, name: str) -> WarmStart:
    resolved = _oidn_defaults(cfg, cfg.model_copy(update={"oidn_network": name}))
    record = oidn_record(name)
    source = {"path": cfg.init_from, "steps": 0, "network": name}
    return WarmStart(resolved, OidnNet.stock(name).state_dict(), source, record)


def warm_start(cfg: TrainingConfig) -> WarmStart:
    """Resolve ``cfg.init_from`` (no-op when unset)."""
    if cfg.init_from is None:
        return WarmStart(cfg, None, None, oidn_record(cfg.oidn_network) if cfg.oidn_network else None)
    network = oidn_network_of(cfg.init_from)
    if network is not None:
        return _oidn_start(cfg, network)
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
    resolved = _oidn_defaults(cfg, cfg.model_copy(update={f: getattr(saved, f) for f in ARCHITECTURE_FIELDS}))
    extra = ckpt.get("extra", {})
    source = {"path": cfg.init_from, "steps": int(ckpt["steps"]),
              **{k: extra[k] for k in ("data", "validation") if k in extra}}
    return WarmStart(resolved, ckpt["state_dict"], source, extra.get("oidn"))
