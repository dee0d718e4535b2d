"""Feature normalisation with training-set statistics (Vogels 2016, §4.1.2 standardisation, §4.1.3 ZCA).

Statistics come from a stream of (N, C, H, W) feature batches in two passes (the mean, then the
covariance of the centred values) accumulated in float64, every pixel one observation. The
``Normalizer`` keeps its mean and matrix as module buffers, so they are saved with the model.
"""
from __future__ import annotations

from collections.abc import Callable, Iterable

import torch
import torch.nn.functional as F
from torch import nn

#: Channels whose standard deviation is below this are constant: scaled by 1, not whitened.
MIN_STD = 1e-6
#: ZCA regulariser, relative to the mean eigenvalue: 1 / sqrt(lambda + eps * mean(lambda)).
ZCA_EPS = 1e-4

Batches = Callable[[], Iterable[torch.Tensor]]


class Normalizer(nn.Module):
    """y = A (x - mean) at every pixel of (N, C, H, W); mean (C,), A (C, C) (identity until fitted)."""

    def __init__(self, channels: int):
        super().__init__()
        self.register_buffer("mean", torch.zeros(channels))
        self.register_buffer("matrix", torch.eye(channels))

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return F.conv2d(x - self.mean.view(1, -1, 1, 1), self.matrix[:, :, None, None])

    def fit(self, batches: Batches, method: str) -> None:
        """Set the statistics from ``batches()`` (same data on each call): 'standardize' (A =
        diag(1 / std)) or 'zca' (A = U diag(1 / sqrt(lambda)) U^T of the covariance)."""
        mean, cov = moments(batches)
        matrix = standardize_matrix(cov) if method == "standardize" else zca_matrix(cov)
        self.mean.copy_(mean.float())
        self.matrix.copy_(matrix.float())


def moments(batches: Batches) -> tuple[torch.Tensor, torch.Tensor]:
    """(mean (C,), population covariance (C, C)) in float64 over every pixel of every batch."""
    total, count = None, 0
    for x in batches():
        s = x.double().sum(dim=(0, 2, 3))
        total = s if total is None else total + s
        count += x.numel() // x.shape[1]
    if total is None:
        raise ValueError("no batches to compute normalisation statistics from")
    mean = total / count
    cov = torch.zeros(len(mean), len(mean), dtype=torch.float64, device=mean.device)
    for x in batches():
        d = (x.double() - mean.view(1, -1, 1, 1)).transpose(0, 1).reshape(len(mean), -1)
        cov += d @ d.T
    return mean.cpu(), (cov / count).cpu()


def standardize_matrix(cov: torch.Tensor) -> torch.Tensor:
    """diag(1 / std); constant channels (std < ``MIN_STD``) get 1."""
    std = cov.diagonal().clamp_min(0).sqrt()
    return torch.diag(torch.where(std < MIN_STD, torch.ones_like(std), 1 / std))


def zca_matrix(cov: torch.Tensor) -> torch.Tensor:
    """Symmetric whitening U diag(1 / sqrt(lambda + eps)) U^T (eq. 4.7, 4.8); constant channels
    are decoupled and scaled by 1."""
    constant = cov.diagonal() < MIN_STD**2
    cov = cov.clone()
    cov[constant, :] = 0
    cov[:, constant] = 0
    cov[constant, constant] = 1
    eigenvalues, u = torch.linalg.eigh(cov)
    eigenvalues = eigenvalues.clamp_min(0)
    scale = 1 / torch.sqrt(eigenvalues + ZCA_EPS * eigenvalues.mean())
    return u @ torch.diag(scale) @ u.T
