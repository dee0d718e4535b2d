"""Checkpoints and the inference-side ``Denoiser``.

A checkpoint is a ``torch.save`` dict of plain types (loadable with ``weights_only=True``):
``version``, ``config`` (TrainingConfig dump), ``features`` (the pre-processor's channel layout),
``state_dict`` (network weights and normalisation statistics), ``steps`` and ``extra`` (training
summary). It is self-contained: denoising needs no patch store. A resumable checkpoint also has
``training`` (``state.training_payload``). ``digest`` is ``content_digest`` of everything else
(``pipeline.core.digest``): a checkpoint whose content no longer matches it, or whose card
(``shipped.card_path``) names another digest, is refused.
"""
from __future__ import annotations

import logging
from collections.abc import Mapping
from pathlib import Path

import numpy as np
import torch
from pydantic import ValidationError

from pipeline.core.atomic import atomic_path
from pipeline.core.digest import content_digest
from pipeline.store.item import FEATURE_CHANNELS
from pipeline.train.device import resolve_device
from pipeline.train.family import Model, build_model, model_layout
from pipeline.train.preprocess import INPUT_BUFFERS, sanitize, to_tensors
from pipeline.train.shipped import read_card
from pipeline.train.tiling import tiled
from schemas.run import TrainingConfig

#: 4: carries its ``digest``; 3: zero-padded convs, no digest (read, with a warning: its content
#: cannot be checked); 2 reflect-padded them (same weights, other outputs: refused).
CHECKPOINT_VERSION = 4
READABLE_VERSIONS = (3, 4)
DIGEST_KEY = "digest"
#: Default tile core of ``Denoiser.denoise`` (pixels per side). Memory is bounded by the region
#: (tile + 2 x margin)^2: about 1 KB per region pixel for the default network (~0.3 GB at 512).
TILE = 512
log = logging.getLogger(__name__)


def save_checkpoint(path: str, model: Model, cfg: TrainingConfig, steps: int, extra: dict | None = None,
                    training: dict | None = None) -> None:
    """Write atomically (``pipeline.core.atomic``); ``training`` makes it resumable (see the module doc)."""
    payload = {
        "version": CHECKPOINT_VERSION,
        "config": cfg.model_dump(),
        "features": model_layout(cfg),
        "state_dict": {k: v.detach().cpu() for k, v in model.state_dict().items()},
        "steps": steps,
        "extra": extra or {},
    }
    if training is not None:
        payload["training"] = training
    payload[DIGEST_KEY] = content_digest(payload)
    with atomic_path(path) as tmp:
        torch.save(payload, tmp)


class CheckpointError(ValueError):
    """A file that is not a checkpoint this code can use (the message names the path and why)."""


def read_checkpoint(path: str) -> dict:
    """The checkpoint dict, after checking it is one this code can use: a CheckpointError (a
    ValueError) naming the path and the problem for anything else, never another exception (not
    a torch file, truncated, a pickle payload, not a dict, content that does not match its
    digest or its card's, a key missing or of the wrong type, another version, non-finite
    weights)."""
    try:
        return _checked(path)
    except CheckpointError:
        raise
    except Exception as exc:  # noqa: BLE001 - whatever a damaged file makes torch or the checks raise
        first = str(exc).strip().splitlines()[0] if str(exc).strip() else "no message"
        raise CheckpointError(f"{path}: not a checkpoint this code can read ({type(exc).__name__}: "
                              f"{first[:200]})") from None


def _checked(path: str) -> dict:
    ckpt = torch.load(path, map_location="cpu", weights_only=True)
    if not isinstance(ckpt, dict):
        raise CheckpointError(f"{path}: holds a {type(ckpt).__name__}, not a checkpoint dict")
    if ckpt.get("version") not in READABLE_VERSIONS:
        raise CheckpointError(f"{path}: checkpoint version {ckpt.get('version')!r:.40}, this code reads "
                              f"{', '.join(map(str, READABLE_VERSIONS))} (the network changed; retrain)")
    _check_digest(path, ckpt)
    kinds = {"config": dict, "features": dict, "state_dict": dict, "steps": int}
    wrong = [k for k, kind in kinds.items() if not isinstance(ckpt.get(k), kind)]
    if wrong:
        raise CheckpointError(f"{path}: key(s) {', '.join(wrong)} missing or of the wrong type")
    try:
        cfg = TrainingConfig.model_validate(ckpt["config"])
    except ValidationError as exc:
        raise CheckpointError(f"{path}: its training config is invalid ({exc.errors()[0]['loc']}: "
                              f"{exc.errors()[0]['msg']})") from None
    if ckpt["features"] != model_layout(cfg):
        raise CheckpointError(f"{path}: trained on features {ckpt['features']}, this code computes "
                              f"{model_layout(cfg)}")
    tensors = ckpt["state_dict"]
    if not all(isinstance(v, torch.Tensor) for v in tensors.values()):
        raise CheckpointError(f"{path}: state_dict holds values that are not tensors")
    bad = {k: int((~torch.isfinite(v)).sum()) for k, v in tensors.items() if v.is_floating_point()}
    bad = {k: n for k, n in bad.items() if n}
    if bad:
        raise CheckpointError(f"{path}: {sum(bad.values())} weights are NaN or infinite (in "
                              f"{', '.join(sorted(bad)[:3])}{' ...' if len(bad) > 3 else ''}); the training diverged: "
                              "retrain, e.g. with a lower learning_rate")
    return ckpt


def _check_digest(path: str, ckpt: dict) -> None:
    """CheckpointError when the content differs from the digest it carries (required from
    version 4) or from the digest its card names."""
    stored = ckpt.get(DIGEST_KEY)
    if stored is None and ckpt["version"] < 4:
        log.warning("%s: a version-%d checkpoint without a digest: its content cannot be checked (saving it "
                    "again adds one)", path, ckpt["version"])
        return
    actual = content_digest({k: v for k, v in ckpt.items() if k != DIGEST_KEY})
    if stored != actual:
        raise CheckpointError(f"{path}: its content does not match its digest (the file was altered or damaged); "
                              "use an intact copy or retrain")
    try:
        card = read_card(Path(path))
    except (OSError, ValueError):  # not a card (or a damaged one): the file's own digest held
        card = None
    if isinstance(card, dict) and DIGEST_KEY in card and card[DIGEST_KEY] != actual:
        raise CheckpointError(f"{path}: its content does not match the digest of its card {Path(path).stem}.json "
                              "(the file was replaced or altered); use the file the card describes or retrain")


def check_buffers(buffers: Mapping[str, np.ndarray], names: tuple[str, ...] = INPUT_BUFFERS) -> tuple[int, int]:
    """(H, W) shared by the buffers ``names`` of ``buffers``; a ValueError names any that is
    missing or whose shape is not (H, W, channels)."""
    missing = [n for n in names if n not in buffers]
    if missing:
        raise ValueError(f"missing input buffers: {', '.join(missing)} (need {', '.join(names)})")
    shapes = {n: tuple(np.shape(buffers[n])) for n in names}
    h, w = shapes["color"][:2]
    wrong = {n: s for n, s in shapes.items() if s != (h, w, FEATURE_CHANNELS[n.removesuffix("_var")])}
    if wrong:
        expected = {n: (h, w, FEATURE_CHANNELS[n.removesuffix("_var")]) for n in wrong}
        raise ValueError(f"buffer shapes disagree with color {shapes['color']}: got {wrong}, expected {expected}")
    return h, w


class Denoiser:
    """A trained network with its pre-processing statistics, ready for full images."""

    def __init__(self, model: Model, cfg: TrainingConfig, steps: int, device: torch.device,
                 extra: dict | None = None):
        self.model = model.to(device).eval()
        self.cfg = cfg
        self.steps = steps
        self.device = device
        #: The checkpoint's training summary (steps planned and done, how it stopped, validation).
        self.extra = extra or {}

    def denoise(self, buffers: Mapping[str, np.ndarray], tile: int = TILE) -> np.ndarray:
        """Denoised colour (H, W, 3) float32 from full-buffer estimates name -> (H, W, C) float32
        (``Item.buffers(spp)``; extra keys are ignored), in ``tiled`` cores of ``tile`` pixels.
        Non-finite inputs are zeroed (logged)."""
        names = self.model.input_buffers
        check_buffers(buffers, names)
        clean, bad = sanitize({k: buffers[k] for k in names})
        if bad:
            log.warning("denoise: replaced %d non-finite input values by 0", bad)
        with torch.inference_mode():
            out = tiled(self.model, self.model.whole_image(to_tensors(clean, names)), tile, self.model.radius,
                        self.model.alignment, self.device)
        return out[0].permute(1, 2, 0).numpy().astype(np.float32, copy=False)


def nonfinite_pixels(buffers: Mapping[str, np.ndarray]) -> int:
    """Pixels with a NaN or infinite value in any of the ``INPUT_BUFFERS`` given (each (H, W, C))."""
    bad = np.zeros(np.shape(buffers["color"])[:2], dtype=bool)
    for name in (n for n in INPUT_BUFFERS if n in buffers):
        bad |= ~np.isfinite(buffers[name]).all(axis=-1)
    return int(bad.sum())


def load_denoiser(path: str, device: str = "cpu") -> Denoiser:
    """Rebuild the ``Denoiser`` saved at ``path`` on ``device`` ('cpu', 'cuda' or 'auto'); a
    ValueError names whatever makes the checkpoint unusable."""
    ckpt = read_checkpoint(path)
    cfg = TrainingConfig.model_validate(ckpt["config"])
    model = build_model(cfg)
    try:
        model.load_state_dict(ckpt["state_dict"])
    except Exception as exc:  # noqa: BLE001 - keys, shapes or dtypes that do not fit
        raise CheckpointError(f"{path}: its weights do not fit the network its config describes "
                              f"({str(exc).strip().splitlines()[0][:200] if str(exc).strip() else type(exc).__name__})"
                              ) from None
    return Denoiser(model, cfg, int(ckpt["steps"]), resolve_device(device), ckpt.get("extra"))
