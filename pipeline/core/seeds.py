"""Named random streams: every seeded choice of the pipeline draws from its own
``numpy.random.SeedSequence``, keyed by what it is for, so adding one never shifts another.

Perturbation sampling keys a stream by (item index, ``Purpose``) under the space's seed (and
re-sample attempt k > 0 of pruning by (index, purpose, k)); the other stages key theirs by a
list of integers that names their unit of work (``keyed``).
"""
from __future__ import annotations

from enum import IntEnum

import numpy as np


class Purpose(IntEnum):
    """Independent sub-streams of one item's perturbation (values are spawn keys: never reuse)."""

    CAMERA = 0
    MATERIALS = 1
    RENDER = 2
    ENVIRONMENT = 3
    TRANSFORMS = 4
    LIGHTS = 5
    PREVIEW = 6


def perturbation_stream(space_seed: int, index: int, purpose: Purpose, attempt: int = 0) -> np.random.SeedSequence:
    """The stream of ``purpose`` for item ``index`` (pruning attempt ``attempt``) of a space."""
    key = (index, int(purpose)) if attempt == 0 else (index, int(purpose), attempt)
    return np.random.SeedSequence(space_seed, spawn_key=key)


def keyed(*key: int) -> np.random.Generator:
    """A generator for one unit of work named by ``key``, e.g. (patch seed, item index) or
    (stress seed, corruption number)."""
    return np.random.default_rng([int(k) for k in key])


def keyed_seed(*key: int) -> int:
    """A 63-bit render seed for one unit of work named by ``key``."""
    return int(np.random.SeedSequence([int(k) for k in key]).generate_state(1)[0] >> 1)
