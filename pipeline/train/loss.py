"""Image losses on linear HDR (N, 3, H, W) tensors; ``y`` is the reference."""
from __future__ import annotations

import torch

EPS = 1e-2


def mape(x: torch.Tensor, y: torch.Tensor, eps: float = EPS) -> torch.Tensor:
    """Mean absolute percentage error: mean(|x - y| / (|y| + eps)), the training loss."""
    return ((x - y).abs() / (y.abs() + eps)).mean()


def relmse(x: torch.Tensor, y: torch.Tensor, eps: float = EPS) -> torch.Tensor:
    """Relative MSE: mean((x - y)^2 / (y^2 + eps)), without sbmc's factor 0.5."""
    return ((x - y) ** 2 / (y * y + eps)).mean()
