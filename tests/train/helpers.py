"""Random network inputs and a spread of model configurations for the train tests."""
from __future__ import annotations

import torch

from pipeline.store.item import FEATURE_CHANNELS
from pipeline.train.preprocess import INPUT_BUFFERS
from schemas.run import TrainingConfig

SMALL = {"channels": 8, "blocks": 1, "kernel_size": 3, "device": "cpu"}
#: One of every kind of component, each small enough for CPU tests.
CONFIGS: dict[str, TrainingConfig] = {
    name: TrainingConfig(**{**SMALL, **change}) for name, change in {
        "kernel": {},
        "direct": {"reconstruction": "direct"},
        "plain_bottleneck_2x2": {"block": "bottleneck", "residual": False, "blocks": 2, "repeats": 2},
        "factorized": {"factorize": True, "albedo_kernel_size": 5},
        "factorized_direct": {"factorize": True, "reconstruction": "direct", "color_features": "gamma"},
        "l2_decomposed": {"kernel_norm": "l2", "color_features": "decomposed"},
        "sum": {"kernel_norm": "sum"},
        "sequential3": {"scales": 3},
        "parallel2": {"scales": 2, "multiscale": "parallel"},
        "unet": {"backbone": "unet", "reconstruction": "direct"},
    }.items()
}


def random_buffers(n: int, h: int, w: int, seed: int = 0) -> dict[str, torch.Tensor]:
    """Plausible raw buffers name -> (n, C, h, w): HDR colour, albedo in [0, 1], unit-ish normals,
    positive depth, visibility in [0, 1], small variances."""
    g = torch.Generator().manual_seed(seed)
    out = {}
    for name in INPUT_BUFFERS:
        c = FEATURE_CHANNELS[name.removesuffix("_var")]
        x = torch.rand(n, c, h, w, generator=g)
        if name == "color":
            x = x * 4
        elif name == "normal":
            x = x * 2 - 1
        elif name == "depth":
            x = 1 + 5 * x
        elif name.endswith("_var"):
            x = 0.1 * x
        out[name] = x
    return out


def randomize(model: torch.nn.Module, seed: int = 0, std: float = 0.2) -> torch.nn.Module:
    """Give every parameter random values (the zero-initialised heads would hide dependencies)."""
    g = torch.Generator().manual_seed(seed)
    with torch.no_grad():
        for p in model.parameters():
            p.copy_(torch.randn(p.shape, generator=g) * std)
    return model


def resealed(ckpt: dict) -> dict:
    """``ckpt`` with its digest recomputed over its (edited) content: what a writer of that
    content would have saved, e.g. a diverged run's NaN weights."""
    from pipeline.core.digest import content_digest
    from pipeline.train.checkpoint import DIGEST_KEY

    body = {k: v for k, v in ckpt.items() if k != DIGEST_KEY}
    return {**body, DIGEST_KEY: content_digest(body)}
