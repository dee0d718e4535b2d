"""What a resumable checkpoint holds besides the model (its ``training`` entry): the optimiser
state, the global RNG states (torch, numpy, python) and the run's progress (``RunState``: step =
data position, elapsed time = with the step the schedule's state, loss curves, best validation,
early-stopping count), all plain types for ``torch.load(weights_only=True)``."""
from __future__ import annotations

import random
from collections.abc import Mapping
from dataclasses import asdict, dataclass, field

import numpy as np
import torch


@dataclass
class RunState:
    """Progress of a training run; ``step`` is also the data position (one batch per step),
    ``phases`` lists [phase name, first step]."""

    step: int = 0
    elapsed_s: float = 0.0
    losses: list[float] = field(default_factory=list)
    phases: list[list] = field(default_factory=list)
    validations: list[dict] = field(default_factory=list)
    best: dict | None = None
    stale: int = 0
    nonfinite: int = 0
    stopped: str | None = None
    data: dict = field(default_factory=dict)


def rng_state() -> dict:
    """The global torch, numpy and python RNG states as plain types."""
    _, keys, pos, has_gauss, gauss = np.random.get_state()
    version, internal, gauss_next = random.getstate()
    return {"torch": torch.get_rng_state(),
            "numpy": {"keys": keys.tolist(), "pos": pos, "has_gauss": has_gauss, "gauss": gauss},
            "python": {"version": version, "internal": list(internal), "gauss_next": gauss_next}}


def set_rng_state(state: Mapping) -> None:
    torch.set_rng_state(state["torch"])
    n = state["numpy"]
    np.random.set_state(("MT19937", np.array(n["keys"], dtype=np.uint32), n["pos"], n["has_gauss"], n["gauss"]))
    p = state["python"]
    random.setstate((p["version"], tuple(p["internal"]), p["gauss_next"]))


def training_payload(state: RunState, optimizer: torch.optim.Optimizer) -> dict:
    """The ``training`` entry of a resumable checkpoint."""
    return {"state": asdict(state), "optimizer": optimizer.state_dict(), "rng": rng_state()}


def restore(ckpt: Mapping, optimizer: torch.optim.Optimizer) -> RunState:
    """Load the optimiser and global RNG states of checkpoint ``ckpt``; returns its run state."""
    optimizer.load_state_dict(ckpt["training"]["optimizer"])
    set_rng_state(ckpt["training"]["rng"])
    return RunState(**ckpt["training"]["state"])
