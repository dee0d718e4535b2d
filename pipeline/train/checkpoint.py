"""Checkpoints and the inference-side ``Denoiser``.

A checkpoint is a ``torch.save`` dict of plain types (loadable with ``weights_only=True``):
``version``, ``state_dict``, ``config`` (TrainingConfig dump), ``features``
(the pre-processor's channel layout), ``standardizer`` (mean/std lists), ``steps`` and ``extra``
(training summary). It is self-contained: denoising needs no patch store.
"""
from __future__ import annotations

import logging
import os
import uuid
from collections.abc import Mapping

import numpy as np
import torch

from pipeline.train.device import resolve_device
from pipeline.train.model import KPCN
from pipeline.train.preprocess import FEATURES, IN_CHANNELS, INPUT_BUFFERS, Standardizer, network_inputs, to_tensors
from schemas.run import TrainingConfig

CHECKPOINT_VERSION = 1
log = logging.getLogger(__name__)


def build_model(cfg: TrainingConfig) -> KPCN:
    return KPCN(IN_CHANNELS, kernel_size=cfg.kernel_size, blocks=cfg.blocks, channels=cfg.channels)


def save_checkpoint(path: str, model: KPCN, cfg: TrainingConfig, standardizer: Standardizer, steps: int,
                    extra: dict | None = None) -> None:
    """Write atomically: a temporary file in the same directory, then ``os.replace``."""
    payload = {
        "version": CHECKPOINT_VERSION,
        "state_dict": {k: v.detach().cpu() for k, v in model.state_dict().items()},
        "config": cfg.model_dump(),
        "features": dict(FEATURES),
        "standardizer": standardizer.state(),
        "steps": steps,
        "extra": extra or {},
    }
    tmp = f"{path}.tmp-{uuid.uuid4().hex[:8]}"
    try:
        torch.save(payload, tmp)
        os.replace(tmp, path)
    finally:
        if os.path.exists(tmp):
            os.remove(tmp)


class Denoiser:
    """A trained network with its pre-processing statistics, ready for full images."""

    def __init__(self, model: KPCN, standardizer: Standardizer, cfg: TrainingConfig, steps: int,
                 device: torch.device):
        self.model = model.to(device).eval()
        self.standardizer = standardizer
        self.cfg = cfg
        self.steps = steps
        self.device = device

    def denoise(self, buffers: Mapping[str, np.ndarray]) -> np.ndarray:
        """Denoised colour (H, W, 3) float32 from full-buffer estimates name -> (H, W, C) float32
        (``Item.buffers(spp)``; extra keys are ignored). Non-finite inputs are zeroed (logged)."""
        with torch.no_grad():
            tensors = to_tensors(buffers, INPUT_BUFFERS, self.device)
            x, color, bad = network_inputs(tensors, self.standardizer)
            if bad:
                log.warning("denoise: replaced %d non-finite input values by 0", bad)
            out = self.model(x, color)
        return out[0].permute(1, 2, 0).cpu().numpy().astype(np.float32)


def load_denoiser(path: str, device: str = "cpu") -> Denoiser:
    """Rebuild the ``Denoiser`` saved at ``path`` on ``device`` ('cpu', 'cuda' or 'auto')."""
    ckpt = torch.load(path, map_location="cpu", weights_only=True)
    if ckpt.get("version") != CHECKPOINT_VERSION:
        raise ValueError(f"{path}: checkpoint version {ckpt.get('version')}, this code reads {CHECKPOINT_VERSION}")
    if ckpt["features"] != FEATURES:
        raise ValueError(f"{path}: trained on features {ckpt['features']}, this code computes {FEATURES}")
    cfg = TrainingConfig.model_validate(ckpt["config"])
    model = build_model(cfg)
    model.load_state_dict(ckpt["state_dict"])
    return Denoiser(model, Standardizer.from_state(ckpt["standardizer"]), cfg, int(ckpt["steps"]),
                    resolve_device(device))
