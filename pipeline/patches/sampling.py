"""Patch origins: uniform, or by dart throwing with importance acceptance.

Dart throwing (as in KPCN's training-data sampling): candidate origins are drawn uniformly; each
is accepted with probability score / max(score), so accepted origins follow the score, and only if
it lies at least ``min_distance`` pixels from every origin accepted before (spreading patches out).
After ``CROWDED_DARTS`` consecutive candidates rejected for distance, the distance is halved
(below 1 px it is dropped), so a small image still yields every requested patch.
"""
from __future__ import annotations

from dataclasses import asdict, dataclass

import numpy as np

CROWDED_DARTS = 32
_BATCH = 256


@dataclass
class DartStats:
    """Counts over every call, for the patch store's attrs."""

    darts: int = 0
    accepted: int = 0
    rejected_importance: int = 0
    rejected_distance: int = 0
    relaxations: int = 0

    def as_dict(self) -> dict:
        return asdict(self)


def uniform_origins(scores: np.ndarray, count: int, rng: np.random.Generator) -> np.ndarray:
    """(count, 2) int (y, x) origins, uniform over the positions of ``scores`` (Py, Px)."""
    return np.stack([rng.integers(0, n, count) for n in scores.shape], axis=1)


def dart_throw(scores: np.ndarray, count: int, rng: np.random.Generator, min_distance: float,
               stats: DartStats) -> np.ndarray:
    """(count, 2) int (y, x) origins over the positions of ``scores`` (Py, Px) >= 0: accepted with
    probability score / max and at least ``min_distance`` (Euclidean, relaxed when crowded) apart."""
    top = float(scores.max())
    accept = scores / top if top > 0 else np.ones_like(scores)
    chosen: list[tuple[int, int]] = []
    crowded = 0
    while len(chosen) < count:
        ys, xs = (rng.integers(0, n, _BATCH) for n in scores.shape)
        for y, x, u in zip(ys, xs, rng.random(_BATCH)):
            stats.darts += 1
            if u >= accept[y, x]:
                stats.rejected_importance += 1
                continue
            if chosen and np.min(np.hypot(*(np.array(chosen) - (y, x)).T)) < min_distance:
                stats.rejected_distance += 1
                crowded += 1
                if crowded == CROWDED_DARTS:
                    min_distance = min_distance / 2 if min_distance >= 2 else 0.0
                    stats.relaxations += 1
                    crowded = 0
                continue
            chosen.append((int(y), int(x)))
            stats.accepted += 1
            crowded = 0
            if len(chosen) == count:
                break
    return np.array(chosen, dtype=np.int64).reshape(count, 2)
